//! Byte-level mutation operators for binary formats (AFL's classic set, without coverage).

/// xorshift64*: fast, deterministic, good enough to pick offsets.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545F4914F6CDD1D)
    }
    /// Uniform in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

/// Values that break length, count and size fields.
const INTERESTING_U32: [u32; 12] = [
    0,
    1,
    2,
    0x7f,
    0xff,
    0x100,
    0xffff,
    0x10000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
];

/// Replaces `out` with a mutant of a random seed: one to four operators.
pub fn mutant(rng: &mut Rng, seeds: &[Vec<u8>], out: &mut Vec<u8>) {
    out.clear();
    if let Some(s) = seeds.get(rng.below(seeds.len())) {
        out.extend_from_slice(s);
    }
    for _ in 0..1 + rng.below(4) {
        op(rng, seeds, out);
    }
}

fn op(rng: &mut Rng, seeds: &[Vec<u8>], b: &mut Vec<u8>) {
    let n = b.len();
    match rng.below(10) {
        // Flip one bit.
        0 if n > 0 => {
            let i = rng.below(n);
            b[i] ^= 1 << rng.below(8);
        }
        // A random byte.
        1 if n > 0 => {
            let i = rng.below(n);
            b[i] = rng.next_u64() as u8;
        }
        // An interesting u32 (little endian, as ROS1, CDR and MCAP lengths are), at a 4-byte
        // boundary half of the time.
        2 | 3 if n >= 4 => {
            let mut i = rng.below(n - 3);
            if rng.below(2) == 0 {
                i &= !3;
            }
            let v = INTERESTING_U32[rng.below(INTERESTING_U32.len())];
            b[i..i + 4].copy_from_slice(&v.to_le_bytes());
        }
        // An interesting u64 (MCAP record lengths and offsets).
        4 if n >= 8 => {
            let i = rng.below(n - 7) & !7;
            let v: u64 = match rng.below(4) {
                0 => 0,
                1 => u64::MAX,
                2 => 1 << 40,
                _ => (n as u64) * 2,
            };
            b[i..i + 8].copy_from_slice(&v.to_le_bytes());
        }
        // Cut the end off.
        5 if n > 0 => b.truncate(rng.below(n)),
        // Delete a range.
        6 if n > 1 => {
            let i = rng.below(n);
            let len = 1 + rng.below((n - i).min(64));
            b.drain(i..i + len);
        }
        // Insert random bytes.
        7 => {
            let i = rng.below(n + 1);
            let len = 1 + rng.below(16);
            let bytes: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
            b.splice(i..i, bytes);
        }
        // Repeat a range (a record twice).
        8 if n > 1 => {
            let i = rng.below(n);
            let len = 1 + rng.below((n - i).min(256));
            let chunk = b[i..i + len].to_vec();
            b.splice(i..i, chunk);
        }
        // Splice in the tail of another seed.
        _ => {
            if let Some(other) = seeds.get(rng.below(seeds.len())) {
                if !other.is_empty() {
                    let at = rng.below(n + 1);
                    let from = rng.below(other.len());
                    b.truncate(at);
                    b.extend_from_slice(&other[from..]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutants_differ_from_their_seed_and_runs_repeat() {
        let seeds = vec![(0u8..=255).collect::<Vec<u8>>()];
        let run = |seed| {
            let mut rng = Rng::new(seed);
            let mut out = Vec::new();
            (0..200)
                .map(|_| {
                    mutant(&mut rng, &seeds, &mut out);
                    out.clone()
                })
                .collect::<Vec<_>>()
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert!(a.iter().filter(|m| **m != seeds[0]).count() > 190);
    }
}
