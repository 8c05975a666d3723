//! Sensor noise from tables drawn once per camera: each row reads them from a random offset,
//! which costs a table read per pixel instead of a random draw.

use super::CameraRenderer;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Length of the precomputed noise tables (read from a random offset per row and frame).
pub(super) const NOISE_LEN: usize = 1 << 16;

/// The noise tables, each long enough for a row of up to 4096 pixels from any offset below
/// [`NOISE_LEN`].
pub(super) struct NoiseTables {
    /// Standard normal draws (depth noise).
    pub(super) normal: Vec<f32>,
    /// RGB pixel noise, uniform in `-amp..=amp` levels, one per channel.
    pub(super) rgb: Vec<i16>,
    /// Uniform `u16` draws (depth holes).
    pub(super) uniform: Vec<u16>,
}

impl NoiseTables {
    /// Draw the tables in a fixed order (normal, RGB, uniform), so a seed gives the same camera.
    pub(super) fn new(rng: &mut ChaCha8Rng, amp: i32) -> NoiseTables {
        NoiseTables {
            normal: (0..NOISE_LEN + 4096)
                .map(|_| crate::world::gauss(rng) as f32)
                .collect(),
            rgb: (0..NOISE_LEN + 3 * 4096)
                .map(|_| rng.gen_range(-amp..=amp) as i16)
                .collect(),
            uniform: (0..NOISE_LEN + 4096).map(|_| rng.gen::<u16>()).collect(),
        }
    }
}

#[inline]
pub(super) fn xorshift(s: &mut u32) -> u32 {
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    *s
}

impl CameraRenderer {
    /// Sensor noise on the colour image, from a table at a random offset per row.
    #[inline(never)]
    pub(super) fn add_rgb_noise(&self, rgb: &mut [u8], seed: &mut u32) {
        if self.cfg.rgb_noise <= 0.0 {
            return;
        }
        let row_len = self.cfg.width as usize * 3;
        for row in rgb.chunks_exact_mut(row_len) {
            let off = (xorshift(seed) as usize) % NOISE_LEN;
            let noise = &self.noise.rgb[off..off + row_len];
            for (p, &n) in row.iter_mut().zip(noise) {
                *p = (*p as i16 + n).clamp(0, 255) as u8;
            }
        }
    }
}
