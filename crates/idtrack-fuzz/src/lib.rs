//! Mutation fuzzing of idtrack's parsers, on stable Rust.
//!
//! Why not `cargo fuzz`: it needs a nightly compiler (sanitizer coverage), and this project builds
//! on stable only. Why not `bolero`: on stable it falls back to random inputs without coverage
//! too, and adds a dependency tree for what a hundred lines do here. What this is instead: for
//! each parser ([`targets`]), valid seed inputs made by idtrack's own writers (or real files),
//! mutated by byte-level operators that find bugs in binary formats (bit flips, interesting
//! integers at aligned offsets, which hit length and size fields, cuts, splices, repeats), fed to
//! the parser under `catch_unwind`. A panic is a crash; the input is kept. An abort (an
//! allocation the allocator refuses) ends the process, which the run script reports.
//!
//! Runs are deterministic for a given seed, so a crash found once is found again.

pub mod mutate;
pub mod seeds;
pub mod targets;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Parses one input; see [`Target::run`].
pub type Parse = Box<dyn Fn(&[u8], &Scratch)>;

/// One fuzz target: a parser and the valid inputs it starts from.
pub struct Target {
    pub name: &'static str,
    /// What the target covers.
    pub about: &'static str,
    pub seeds: Vec<Vec<u8>>,
    /// Parses one input. Errors are fine (they are what bad input should get); a panic is a
    /// crash.
    pub run: Parse,
}

/// Per-run scratch space: a file to hand path-based readers, on a RAM disk when there is one.
pub struct Scratch {
    pub dir: PathBuf,
}

impl Scratch {
    pub fn new(tag: &str) -> std::io::Result<Self> {
        let base = if std::path::Path::new("/dev/shm").is_dir() {
            PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        let dir = base.join(format!("idtrack-fuzz-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir)?;
        Ok(Scratch { dir })
    }
    /// Writes `data` to the scratch file `name` and returns its path.
    pub fn file(&self, name: &str, data: &[u8]) -> PathBuf {
        let p = self.dir.join(name);
        // A failed write leaves the reader a missing or short file: still a valid test.
        let _ = std::fs::write(&p, data);
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A panic found.
#[derive(Debug, Clone)]
pub struct Crash {
    pub message: String,
    pub input: Vec<u8>,
}

/// What one target's run did.
#[derive(Debug, Clone)]
pub struct Report {
    pub target: &'static str,
    pub executions: u64,
    pub crashes: Vec<Crash>,
    /// The slowest single input, seconds (a parser that hangs shows here), and the input.
    pub slowest_s: f64,
    pub slowest: Vec<u8>,
    pub elapsed_s: f64,
}

/// How long to fuzz one target.
#[derive(Debug, Clone, Copy)]
pub struct Budget {
    pub executions: u64,
    /// Stop earlier when this much time has passed.
    pub time: Option<Duration>,
    pub seed: u64,
}

/// Fuzzes one target: the seeds as they are first, then mutants. Panics are caught and kept
/// (the first 20, distinct by message); the panic hook is silenced meanwhile.
pub fn fuzz(target: &Target, scratch: &Scratch, budget: Budget) -> Report {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = mutate::Rng::new(budget.seed ^ fnv(target.name));
    let t0 = Instant::now();
    let mut report = Report {
        target: target.name,
        executions: 0,
        crashes: Vec::new(),
        slowest_s: 0.0,
        slowest: Vec::new(),
        elapsed_s: 0.0,
    };
    let mut input = Vec::new();
    while report.executions < budget.executions {
        if budget.time.is_some_and(|t| t0.elapsed() >= t) {
            break;
        }
        let i = report.executions as usize;
        if i < target.seeds.len() {
            input.clone_from(&target.seeds[i]);
        } else {
            mutate::mutant(&mut rng, &target.seeds, &mut input);
        }
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| (target.run)(&input, scratch)));
        let took = t.elapsed().as_secs_f64();
        if took > report.slowest_s {
            report.slowest_s = took;
            report.slowest.clone_from(&input);
        }
        report.executions += 1;
        if let Err(p) = r {
            let message = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panic".into());
            if report.crashes.len() < 20 && !report.crashes.iter().any(|c| c.message == message) {
                report.crashes.push(Crash {
                    message,
                    input: input.clone(),
                });
            }
        }
    }
    report.elapsed_s = t0.elapsed().as_secs_f64();
    std::panic::set_hook(hook);
    report
}

fn fnv(s: &str) -> u64 {
    s.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}
