//! Pass 1 of a frame: per 2D ray bin, one ray cast whose hits (near to far) become the row
//! spans of that bin, each pixel claimed once; and the per-pixel queries that read those spans.

use super::face::{drawn_extent, side_colour};
use super::raster::light_at;
use super::CameraRenderer;
use crate::geom::{cast_all_where, Owner, Part, Prim};
use crate::scenario::Lighting;
use crate::world::Person;
use idtrack_core::Pose2D;

/// How a span's depth varies with the row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum SpanKind {
    /// A vertical surface: constant depth.
    Side,
    /// A horizontal top (table, seat) at `k / (v - cy)`.
    Top,
    Floor,
    Ceiling,
}

/// A run of rows `v0..=v1` of one column showing one surface.
#[derive(Debug, Clone, Copy)]
pub(super) struct Span {
    pub(super) v0: u16,
    pub(super) v1: u16,
    pub(super) kind: SpanKind,
    pub(super) label: u16,
    /// Depth (side) or plane constant `fy * (h_cam - z)` (top).
    pub(super) z: f32,
    pub(super) colour: [u8; 3],
}

pub(super) fn label_of(owner: Owner) -> u16 {
    match owner {
        Owner::Person { idx, part } => {
            let p = match part {
                Part::LegL | Part::LegR => 0,
                Part::Torso => 1,
                Part::ArmL | Part::ArmR => 2,
                Part::Neck => 3,
                Part::Head => 4,
            };
            1 + idx * 8 + p
        }
        _ => 0,
    }
}

/// Label value of a person's head in the label buffer.
pub(super) fn head_label(idx: usize) -> u16 {
    1 + idx as u16 * 8 + 4
}

impl CameraRenderer {
    /// The bins each primitive can cover from `o` looking along `heading`: its bearing interval
    /// through the lateral factor `tan(bearing)` (front half only). Walls cover all bins.
    fn bound_prims(&mut self, prims: &[Prim], o: [f64; 2], heading: f64) {
        let nb = self.tilt.n_bins;
        let all = (0u32, nb as u32 - 1);
        let lim = std::f64::consts::FRAC_PI_2 - 1e-9;
        let (b0, per_l) = (self.tilt.b0, self.tilt.per_l);
        self.prim_bins.clear();
        for p in prims {
            let r = match p.bearing_interval(o, heading) {
                None => all,
                Some((lo, hi)) => {
                    let (lo, hi) = (lo.max(-lim), hi.min(lim));
                    if lo > hi {
                        (1, 0)
                    } else {
                        // Bin = b0 - per_l * lateral; one bin of margin each side.
                        let first = (b0 - per_l * hi.tan()).floor() - 1.0;
                        let last = (b0 - per_l * lo.tan()).ceil() + 1.0;
                        if last < 0.0 || first > (nb - 1) as f64 {
                            (1, 0)
                        } else {
                            (first.max(0.0) as u32, (last as u32).min(nb as u32 - 1))
                        }
                    }
                }
            };
            self.prim_bins.push(r);
        }
    }

    /// Pass 1: per bin, cast one 2D ray and turn its hits (near to far) into row spans.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn column_pass(
        &mut self,
        cam: Pose2D,
        hc: f64,
        prims: &[Prim],
        people: &[Person],
        lighting: &Lighting,
        pixels: &mut [f64],
        room_height: f64,
        ceiling: [u8; 3],
    ) {
        let h = self.cfg.height as usize;
        let nb = self.tilt.n_bins;
        let fy = self.info.fy;
        let horizon = self.info.cy - fy * self.tilt.tan;
        let ceil_col = crate::world::shade(ceiling, lighting.ambient.clamp(0.5, 1.1));
        let (s, c) = cam.theta.sin_cos();
        let o = [cam.x, cam.y];
        self.bound_prims(prims, o, cam.theta);
        self.spans.clear();
        for u in 0..nb {
            self.col_start[u] = self.spans.len();
            let l = self.bin_left[u];
            // forward + l * left, forward component 1 => t is the forward distance.
            let d = [c - l * s, s + l * c];
            let dn = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let bins = &self.prim_bins;
            let ub = u as u32;
            cast_all_where(prims, o, d, &mut self.hits, |i| {
                bins[i].0 <= ub && ub <= bins[i].1
            });
            self.free.clear();
            self.free.push((0, h as i32 - 1));
            for k in 0..self.hits.len() {
                if self.free.is_empty() {
                    break;
                }
                let (pi, hit) = self.hits[k];
                let p = &prims[pi];
                let z = hit.t_in;
                if z < 0.02 {
                    continue;
                }
                let lab = label_of(p.owner);
                let px = o[0] + z * d[0];
                let py = o[1] + z * d[1];
                let lambert = 0.55 + 0.45 * (-(hit.nx * d[0] + hit.ny * d[1]) / dn).max(0.0);
                let bright = light_at(lighting, px, py) * lambert;
                let (z0, z1) = drawn_extent(p, &hit, dn);
                let v_top = self.row_of(hc - z1, z);
                let v_bot = self.row_of(hc - z0, z);
                let r0 = v_top.ceil().max(0.0) as i32;
                let r1 = (v_bot.floor() as i32).min(h as i32 - 1);
                let mut n = 0.0;
                if r0 <= r1 {
                    let (colour, split) = side_colour(p, &hit, people, v_top, v_bot, r0, r1);
                    let zf = z as f32;
                    if split >= r0 {
                        let hair = crate::world::shade(p.colour, bright);
                        n += self.claim(r0, split, SpanKind::Side, zf, hair, lab);
                    }
                    let side = crate::world::shade(colour, bright);
                    n += self.claim(split + 1, r1, SpanKind::Side, zf, side, lab);
                }
                // Top cap, visible from above.
                if p.z1 < hc && hit.t_out > z {
                    let v_far = self.row_of(hc - p.z1, hit.t_out);
                    let c0 = v_far.ceil().max(0.0) as i32;
                    let c1 = (v_top.ceil() as i32 - 1).min(h as i32 - 1);
                    if c0 <= c1 {
                        let top = crate::world::shade(p.colour, light_at(lighting, px, py) * 1.05);
                        n += self.claim(c0, c1, SpanKind::Top, (fy * (hc - p.z1)) as f32, top, lab);
                    }
                }
                if let Owner::Person { idx, .. } = p.owner {
                    pixels[idx as usize] += n;
                }
            }
            // Floor below the horizon, ceiling above, in the rows still free.
            let free = std::mem::take(&mut self.free);
            for &(a, b) in &free {
                let split = (horizon.floor() as i32).clamp(a - 1, b);
                if a <= split {
                    self.spans.push(Span {
                        v0: a as u16,
                        v1: split as u16,
                        kind: SpanKind::Ceiling,
                        label: 0,
                        z: (fy * (room_height - hc)) as f32,
                        colour: ceil_col,
                    });
                }
                if split < b {
                    self.spans.push(Span {
                        v0: (split + 1) as u16,
                        v1: b as u16,
                        kind: SpanKind::Floor,
                        label: 0,
                        z: (fy * hc) as f32,
                        colour: [0; 3],
                    });
                }
            }
            self.free = free;
            // Sort this bin's spans by row (few spans: insertion sort).
            let col = &mut self.spans[self.col_start[u]..];
            for i in 1..col.len() {
                let mut j = i;
                while j > 0 && col[j - 1].v0 > col[j].v0 {
                    col.swap(j - 1, j);
                    j -= 1;
                }
            }
        }
        self.col_start[nb] = self.spans.len();
    }

    /// Take rows `r0..=r1` out of the free intervals of the current bin, pushing a span for
    /// each free piece. Returns the number of image pixels claimed (rows, weighted by pixels per
    /// bin when pitched).
    fn claim(
        &mut self,
        r0: i32,
        r1: i32,
        kind: SpanKind,
        z: f32,
        colour: [u8; 3],
        label: u16,
    ) -> f64 {
        if r0 > r1 {
            return 0.0;
        }
        let mut n = 0.0;
        self.free_next.clear();
        for &(a, b) in &self.free {
            let lo = a.max(r0);
            let hi = b.min(r1);
            if lo > hi {
                self.free_next.push((a, b));
                continue;
            }
            if a < lo {
                self.free_next.push((a, lo - 1));
            }
            if hi < b {
                self.free_next.push((hi + 1, b));
            }
            self.spans.push(Span {
                v0: lo as u16,
                v1: hi as u16,
                kind,
                label,
                z,
                colour,
            });
            n += if self.tilt.pitched {
                self.row_weight[hi as usize + 1] - self.row_weight[lo as usize]
            } else {
                (hi - lo + 1) as f64
            };
        }
        std::mem::swap(&mut self.free, &mut self.free_next);
        n
    }

    /// Call `f(u, v)` for every pixel of the box `u0..=u1, v0..=v1` that shows label `lab`.
    pub(super) fn for_label_pixels(
        &self,
        lab: u16,
        u0: usize,
        u1: usize,
        v0: usize,
        v1: usize,
        mut f: impl FnMut(usize, usize),
    ) {
        if u0 > u1 || v0 > v1 {
            return;
        }
        if !self.tilt.pitched {
            for u in u0..=u1 {
                for sp in &self.spans[self.col_start[u]..self.col_start[u + 1]] {
                    if sp.label == lab {
                        for v in (sp.v0 as usize).max(v0)..=(sp.v1 as usize).min(v1) {
                            f(u, v);
                        }
                    }
                }
            }
            return;
        }
        for v in v0..=v1 {
            for u in u0..=u1 {
                if self
                    .span_at(u as u32, v as u32)
                    .is_some_and(|s| s.label == lab)
                {
                    f(u, v);
                }
            }
        }
    }

    /// Noiseless depth (metres along the optical axis) of pixel `(u, v)` in the last frame.
    pub fn depth_at(&self, u: u32, v: u32) -> f32 {
        let Some(s) = self.span_at(u, v) else {
            return 0.0;
        };
        let rg = self.rows[v as usize];
        if s.kind == SpanKind::Side {
            s.z * rg.inv_zl
        } else {
            s.z / rg.dv.abs().max(1e-3)
        }
    }

    /// Owner label of pixel `(u, v)` in the last frame: 0 for the room and clutter,
    /// `1 + 8 * person + part` for people (part 0 legs, 1 torso, 2 arms, 3 neck, 4 head).
    pub fn label_at(&self, u: u32, v: u32) -> u16 {
        self.span_at(u, v).map(|s| s.label).unwrap_or(0)
    }

    pub(super) fn span_at(&self, u: u32, v: u32) -> Option<&Span> {
        if u >= self.cfg.width || v >= self.cfg.height || self.spans.is_empty() {
            return None;
        }
        let b = self.bin_of(u as usize, v as usize);
        self.spans[self.col_start[b]..self.col_start[b + 1]]
            .iter()
            .find(|s| s.v0 as u32 <= v && v <= s.v1 as u32)
    }
}
