//! Pass 2 of a frame: rows in memory order from a per-bin state that changes only where a span
//! starts: noiseless depth, colour, the lit floor's tiles.

use super::spans::{Span, SpanKind};
use super::CameraRenderer;
use crate::scenario::Lighting;
use idtrack_core::Pose2D;

/// Brightness at a world point.
pub fn light_at(l: &Lighting, x: f64, y: f64) -> f64 {
    let mut b = l.ambient + l.gradient[0] * x + l.gradient[1] * y;
    for s in &l.spots {
        let d2 = (x - s.x).powi(2) + (y - s.y).powi(2);
        if d2 < s.r * s.r {
            // Full effect at the centre, fading out smoothly to the rim.
            let w = 1.0 - d2 / (s.r * s.r);
            b *= 1.0 + (s.factor - 1.0) * w * w * (3.0 - 2.0 * w);
        }
    }
    b.clamp(0.2, 1.3)
}

/// What each bin (or pixel) shows in the current row. Depth is `a * inv_zl + k * inv_dv`: a side
/// has `k = 0`, a plane `a = 0`, so both are one multiply-add per pixel.
#[derive(Debug, Clone, Default)]
pub(super) struct RowState {
    pub(super) a: Vec<f32>,
    pub(super) k: Vec<f32>,
    pub(super) colour: Vec<u8>,
    pub(super) floor: Vec<u8>,
}

impl RowState {
    pub(super) fn new(n: usize) -> RowState {
        RowState {
            a: vec![0.0; n],
            k: vec![0.0; n],
            colour: vec![0; 3 * n],
            floor: vec![0; n],
        }
    }
    #[inline]
    fn set(&mut self, i: usize, sp: &Span) {
        let side = sp.kind == SpanKind::Side;
        self.a[i] = if side { sp.z } else { 0.0 };
        self.k[i] = if side { 0.0 } else { sp.z };
        self.colour[3 * i..3 * i + 3].copy_from_slice(&sp.colour);
        self.floor[i] = (sp.kind == SpanKind::Floor) as u8;
    }
}

/// Fill `dst` (whole RGB pixels) with one colour.
#[inline]
fn fill3(dst: &mut [u8], c: [u8; 3]) {
    for px in dst.chunks_exact_mut(3) {
        px.copy_from_slice(&c);
    }
}

impl CameraRenderer {
    /// Sort the span starts by row (counting sort), so the row pass updates only what changes.
    fn build_events(&mut self) {
        let h = self.cfg.height as usize;
        self.ev_start.iter_mut().for_each(|x| *x = 0);
        for b in 0..self.tilt.n_bins {
            for sp in &self.spans[self.col_start[b] + 1..self.col_start[b + 1]] {
                self.ev_start[sp.v0 as usize + 1] += 1;
            }
        }
        for v in 0..h {
            self.ev_start[v + 1] += self.ev_start[v];
        }
        let n = self.ev_start[h] as usize;
        self.events.clear();
        self.events.resize(n, (0, 0));
        // Fill with a moving cursor per row, then restore the starts.
        let mut cursor = self.ev_start.clone();
        for b in 0..self.tilt.n_bins {
            for si in self.col_start[b] + 1..self.col_start[b + 1] {
                let v = self.spans[si].v0 as usize;
                self.events[cursor[v] as usize] = (b as u32, si as u32);
                cursor[v] += 1;
            }
        }
    }

    /// Pass 2: rasterise rows in memory order: colour (when `rgb` is not empty), noiseless depth,
    /// then the sensor's depth model.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub(super) fn rasterise(
        &mut self,
        rgb: &mut [u8],
        depth_out: &mut [u16],
        seed: &mut u32,
        cam: Pose2D,
        hc: f64,
        floor: [u8; 3],
        lighting: &Lighting,
    ) {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let images = !rgb.is_empty();
        let floor_dark = crate::world::shade(floor, 0.88);
        let (s, c) = cam.theta.sin_cos();
        let (fx, fy, cx) = (self.info.fx, self.info.fy as f32, self.info.cx);
        self.build_events();
        let mut st = std::mem::take(&mut self.st);
        let mut g = std::mem::take(&mut self.gathered);
        for b in 0..self.tilt.n_bins {
            st.set(b, &self.spans[self.col_start[b]]);
        }
        let mut drow = std::mem::take(&mut self.depth);
        for v in 0..h {
            for &(b, si) in &self.events[self.ev_start[v] as usize..self.ev_start[v + 1] as usize] {
                st.set(b as usize, &self.spans[si as usize]);
            }
            let rg = self.rows[v];
            let inv_dv = 1.0 / rg.dv.abs().max(1e-3);
            let inv_zl = rg.inv_zl;
            // Unpitched, bins are columns; pitched, gather each pixel's bin.
            let row: &RowState = if self.tilt.pitched {
                let last = self.tilt.n_bins as i64 - 1;
                let (base, step) = (rg.bin_base, rg.bin_step);
                let gc = g.colour.chunks_exact_mut(3);
                for (u, (((ga, gk), gc), gf)) in
                    g.a.iter_mut()
                        .zip(g.k.iter_mut())
                        .zip(gc)
                        .zip(g.floor.iter_mut())
                        .enumerate()
                {
                    // As `bin_of`.
                    let b = ((base + u as i64 * step) >> 16).clamp(0, last) as usize;
                    *ga = st.a[b];
                    *gk = st.k[b];
                    gc.copy_from_slice(&st.colour[3 * b..3 * b + 3]);
                    *gf = st.floor[b];
                }
                &g
            } else {
                &st
            };
            for ((d, &a), &k) in drow.iter_mut().zip(&row.a[..w]).zip(&row.k[..w]) {
                *d = a * inv_zl + k * inv_dv;
            }
            if images {
                let crow = &mut rgb[v * w * 3..(v + 1) * w * 3];
                crow.copy_from_slice(&row.colour[..3 * w]);
                if rg.dv > 0.0 {
                    // The floor in 0.5 m tiles. Along a row the floor point is linear in u:
                    // x = x0 + xu * u (likewise y), so tiles are runs between analytic crossings.
                    let floor_t = (fy * hc as f32 * inv_dv) as f64 * rg.zl;
                    let k = floor_t / (fx * rg.zl);
                    // Lateral factor of pixel u is -(u - cx) / (fx zl); tile coordinates 2x + 1024.
                    let gx0 = 2.0 * (cam.x + floor_t * c - k * s * cx) + 1024.0;
                    let gxu = 2.0 * k * s;
                    let gy0 = 2.0 * (cam.y + floor_t * s + k * c * cx) + 1024.0;
                    let gyu = -2.0 * k * c;
                    // Brightness at the row's centre (light varies slowly).
                    let um = (w / 2) as f64;
                    let bl = light_at(
                        lighting,
                        (gx0 + gxu * um - 1024.0) / 2.0,
                        (gy0 + gyu * um - 1024.0) / 2.0,
                    ) as f32;
                    let (c0, c1) = (shade_f32(floor, bl), shade_f32(floor_dark, bl));
                    let fl = &row.floor[..w];
                    let mut u = run_end(fl, 0, 0);
                    while u < w {
                        let e = run_end(fl, u, 1);
                        fill_tiles(&mut crow[3 * u..3 * e], u, [gx0, gxu, gy0, gyu], c0, c1);
                        u = run_end(fl, e, 0);
                    }
                }
            }
            if !depth_out.is_empty() {
                let mut hole = std::mem::take(&mut self.hole_row);
                self.depth_row(&drow, &mut hole, &mut depth_out[v * w..(v + 1) * w], seed);
                self.hole_row = hole;
            }
        }
        self.depth = drow;
        self.st = st;
        self.gathered = g;
    }
}

/// End of the run of bytes equal to `x` (0 or 1) that starts at `u`, eight at a time.
#[inline]
fn run_end(f: &[u8], mut u: usize, x: u8) -> usize {
    let word = u64::from_ne_bytes([x; 8]);
    while u + 8 <= f.len() && u64::from_ne_bytes(f[u..u + 8].try_into().unwrap()) == word {
        u += 8;
    }
    while u < f.len() && f[u] == x {
        u += 1;
    }
    u
}

/// Fill the floor pixels `u0..` of `dst` with the checkerboard whose tile coordinates are
/// `g = [gx0, gxu, gy0, gyu]` (`floor(gx0 + gxu * u) + floor(gy0 + gyu * u)` even: `c0`).
fn fill_tiles(dst: &mut [u8], u0: usize, g: [f64; 4], c0: [u8; 3], c1: [u8; 3]) {
    let end = u0 + dst.len() / 3;
    let [gx0, gxu, gy0, gyu] = g;
    // First pixel after `u` whose tile index along one axis differs from `i`.
    let next = |u: usize, i: f64, g0: f64, gu: f64| -> usize {
        if gu.abs() < 1e-12 {
            return end;
        }
        let t = if gu > 0.0 {
            ((i + 1.0 - g0) / gu).ceil()
        } else {
            ((i - g0) / gu).floor() + 1.0
        };
        if t.is_finite() && t > u as f64 {
            (t.min(end as f64)) as usize
        } else {
            u + 1
        }
    };
    let mut u = u0;
    while u < end {
        let uf = u as f64;
        let ix = (gx0 + gxu * uf).floor();
        let iy = (gy0 + gyu * uf).floor();
        let e = next(u, ix, gx0, gxu).min(next(u, iy, gy0, gyu)).min(end);
        let col = if (ix as i64 + iy as i64) & 1 == 0 {
            c0
        } else {
            c1
        };
        fill3(&mut dst[3 * (u - u0)..3 * (e - u0)], col);
        u = e;
    }
}

#[inline]
fn shade_f32(c: [u8; 3], f: f32) -> [u8; 3] {
    [
        (c[0] as f32 * f).min(255.0) as u8,
        (c[1] as f32 * f).min(255.0) as u8,
        (c[2] as f32 * f).min(255.0) as u8,
    ]
}
