//! The depth sensor's model, applied to one row of noiseless depth.

use super::noise::{xorshift, NOISE_LEN};
use super::CameraRenderer;

impl CameraRenderer {
    /// One row of depth as a RealSense gives it: 16-bit millimetres, noise growing with Z^2,
    /// the stereo shadow beside near objects, speckle holes (more far away), 0 outside the valid
    /// range.
    ///
    /// The shadow: the D435 computes depth in its left imager, so just left of a foreground
    /// object's left edge the background is seen by one imager only and has no depth; the band is
    /// `fx * B * (1/Z_near - 1/Z_far)` pixels wide.
    pub(super) fn depth_row(
        &self,
        row: &[f32],
        hole_row: &mut [u8],
        out: &mut [u16],
        seed: &mut u32,
    ) {
        let w = row.len();
        let (a, k) = (self.cfg.depth_noise_a as f32, self.cfg.depth_noise_k as f32);
        let (zmin, zmax) = (self.cfg.depth_min as f32, self.cfg.depth_max as f32);
        let fb = (self.info.fx * self.cfg.baseline_m) as f32;
        // Hole probability 0.2 % + 2 % (Z / Z_max)^2, as a threshold on a uniform u16.
        let hole_k = 0.02 * 65536.0 / (zmax * zmax);
        hole_row.fill(0);
        // Depth steps are rare: test 16 pixel pairs at a time branch-free, look closer only
        // where a chunk has one.
        const CH: usize = 16;
        let mut u0 = 1;
        while u0 < w {
            let u1 = (u0 + CH).min(w);
            let step = row[u0..u1]
                .iter()
                .zip(&row[u0 - 1..u1 - 1])
                .fold(false, |acc, (&z, &zl)| acc | (zl > z * 1.1));
            if step {
                for u in u0..u1 {
                    let (z, zl) = (row[u], row[u - 1]);
                    if zl > z * 1.1 {
                        let band = ((fb * (1.0 / z - 1.0 / zl.min(50.0))) as usize)
                            .min(40)
                            .min(u);
                        hole_row[u - band..u].fill(1);
                    }
                }
            }
            u0 = u1;
        }
        let o1 = (xorshift(seed) as usize) % NOISE_LEN;
        let o2 = (xorshift(seed) as usize) % NOISE_LEN;
        let normal = &self.noise.normal[o1..o1 + w];
        let uni = &self.noise.uniform[o2..o2 + w];
        for ((((o, &z), &n), &un), &hr) in out
            .iter_mut()
            .zip(row)
            .zip(normal)
            .zip(uni)
            .zip(hole_row.iter())
        {
            let zn = z + (a + k * z * z) * n;
            // Branch-free so that the loop vectorises.
            let ok =
                ((un as f32) >= 131.0 + hole_k * z * z) & (hr == 0) & (zn >= zmin) & (zn <= zmax);
            // Millimetres rounded to nearest: adding 2^23 puts the integer in the low mantissa
            // bits (exact for 0..=65535), which vectorises where a float cast does not.
            let mm = ((zn * 1000.0).clamp(0.0, 65535.0) + 8_388_608.0).to_bits() as u16;
            *o = if ok { mm } else { 0 };
        }
    }
}
