//! The one 2D ray caster shared by the laser and the camera.
//!
//! All geometry of the world is a vertical extrusion of a 2D footprint (circle, ellipse, segment,
//! oriented rectangle) over a height range `[z0, z1]`. A laser beam is a 2D ray at the laser's
//! height; a camera column is a 2D ray whose hits are then spread over image rows through the
//! pinhole (see `camera`). This is what makes rendering fast: no per-pixel 3D ray casting.

/// A footprint on the ground plane, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Circle {
        c: [f64; 2],
        r: f64,
    },
    /// Semi-axis `a` along direction `(cos, sin)`, `b` across it.
    Ellipse {
        c: [f64; 2],
        a: f64,
        b: f64,
        cos: f64,
        sin: f64,
    },
    /// A thin wall from `a` to `b` (seen from both sides).
    Segment {
        a: [f64; 2],
        b: [f64; 2],
    },
    /// A rectangle with half extents `hx` along `(cos, sin)` and `hy` across.
    Rect {
        c: [f64; 2],
        hx: f64,
        hy: f64,
        cos: f64,
        sin: f64,
    },
}

/// Which body part of a person a primitive is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    LegL,
    LegR,
    Torso,
    ArmL,
    ArmR,
    Neck,
    Head,
}

impl Part {
    pub fn is_leg(self) -> bool {
        matches!(self, Part::LegL | Part::LegR)
    }
}

/// What a primitive belongs to (for ground truth: who did the laser or the camera see).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Owner {
    /// Room walls and extra walls.
    Wall,
    /// Static clutter, by index of the primitive.
    Clutter,
    /// Person `idx` (index in the scenario), body part `part`.
    Person { idx: u16, part: Part },
}

/// A vertical extrusion of a footprint with a colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prim {
    pub shape: Shape,
    pub z0: f64,
    pub z1: f64,
    pub colour: [u8; 3],
    pub owner: Owner,
}

/// Where a ray enters and leaves a footprint, in units of the ray direction's length, with the
/// outward unit normal at the entry point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t_in: f64,
    pub t_out: f64,
    pub nx: f64,
    pub ny: f64,
}

const EPS: f64 = 1e-9;

impl Shape {
    pub fn circle(x: f64, y: f64, r: f64) -> Shape {
        Shape::Circle { c: [x, y], r }
    }
    pub fn ellipse(x: f64, y: f64, a: f64, b: f64, yaw: f64) -> Shape {
        Shape::Ellipse {
            c: [x, y],
            a,
            b,
            cos: yaw.cos(),
            sin: yaw.sin(),
        }
    }
    pub fn rect(x: f64, y: f64, hx: f64, hy: f64, yaw: f64) -> Shape {
        Shape::Rect {
            c: [x, y],
            hx,
            hy,
            cos: yaw.cos(),
            sin: yaw.sin(),
        }
    }

    /// Intersect the ray `o + t d` (t > 0; `d` need not be unit length).
    #[inline]
    pub fn intersect(&self, o: [f64; 2], d: [f64; 2]) -> Option<Hit> {
        match *self {
            Shape::Circle { c, r } => {
                let ox = o[0] - c[0];
                let oy = o[1] - c[1];
                let (t_in, t1) = unit_circle_ray([ox / r, oy / r], [d[0] / r, d[1] / r])?;
                let nx = (ox + t_in * d[0]) / r;
                let ny = (oy + t_in * d[1]) / r;
                Some(Hit {
                    t_in,
                    t_out: t1,
                    nx,
                    ny,
                })
            }
            Shape::Ellipse { c, a, b, cos, sin } => {
                // Into the ellipse frame, scaled to a unit circle; t is unchanged by the linear map.
                let [lx, ly] = to_local([o[0] - c[0], o[1] - c[1]], cos, sin);
                let [dx, dy] = to_local(d, cos, sin);
                let (lx, ly, dx, dy) = (lx / a, ly / b, dx / a, dy / b);
                let (t_in, t1) = unit_circle_ray([lx, ly], [dx, dy])?;
                // Normal of x^2/a^2 + y^2/b^2 = 1 at the local point is (x/a^2, y/b^2).
                let hx = (lx + t_in * dx) / a;
                let hy = (ly + t_in * dy) / b;
                let nx = hx * cos - hy * sin;
                let ny = hx * sin + hy * cos;
                let n = (nx * nx + ny * ny).sqrt().max(EPS);
                Some(Hit {
                    t_in,
                    t_out: t1,
                    nx: nx / n,
                    ny: ny / n,
                })
            }
            Shape::Segment { a, b } => {
                let ex = b[0] - a[0];
                let ey = b[1] - a[1];
                let den = d[0] * ey - d[1] * ex;
                if den.abs() < EPS {
                    return None;
                }
                let wx = a[0] - o[0];
                let wy = a[1] - o[1];
                let t = (wx * ey - wy * ex) / den;
                let s = (wx * d[1] - wy * d[0]) / den;
                if t <= EPS || !(0.0..=1.0).contains(&s) {
                    return None;
                }
                let len = (ex * ex + ey * ey).sqrt();
                let (mut nx, mut ny) = (-ey / len, ex / len);
                if nx * d[0] + ny * d[1] > 0.0 {
                    nx = -nx;
                    ny = -ny;
                }
                Some(Hit {
                    t_in: t,
                    t_out: t,
                    nx,
                    ny,
                })
            }
            Shape::Rect {
                c,
                hx,
                hy,
                cos,
                sin,
            } => {
                let [lx, ly] = to_local([o[0] - c[0], o[1] - c[1]], cos, sin);
                let [dx, dy] = to_local(d, cos, sin);
                let mut t_enter = f64::NEG_INFINITY;
                let mut t_exit = f64::INFINITY;
                let mut axis = 0usize;
                for (k, (l, dd, h)) in [(lx, dx, hx), (ly, dy, hy)].into_iter().enumerate() {
                    if dd.abs() < EPS {
                        if l.abs() > h {
                            return None;
                        }
                        continue;
                    }
                    let mut t0 = (-h - l) / dd;
                    let mut t1 = (h - l) / dd;
                    if t0 > t1 {
                        std::mem::swap(&mut t0, &mut t1);
                    }
                    if t0 > t_enter {
                        t_enter = t0;
                        axis = k;
                    }
                    t_exit = t_exit.min(t1);
                }
                if t_exit < t_enter || t_exit < EPS {
                    return None;
                }
                let t_in = t_enter.max(0.0);
                let (lnx, lny) = if axis == 0 {
                    (-dx.signum(), 0.0)
                } else {
                    (0.0, -dy.signum())
                };
                Some(Hit {
                    t_in,
                    t_out: t_exit,
                    nx: lnx * cos - lny * sin,
                    ny: lnx * sin + lny * cos,
                })
            }
        }
    }

    /// Distance from `p` to the footprint's boundary (negative inside) and the unit direction from
    /// the footprint towards `p`. Used for the social-force repulsion and robot collisions.
    pub fn distance(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match *self {
            Shape::Circle { c, r } => point_dist(p, c, r),
            // People are the only ellipses; their mean radius is close enough for repulsion.
            Shape::Ellipse { c, a, b, .. } => point_dist(p, c, 0.5 * (a + b)),
            Shape::Segment { a, b } => {
                let ex = b[0] - a[0];
                let ey = b[1] - a[1];
                let l2 = (ex * ex + ey * ey).max(EPS);
                let s = (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / l2).clamp(0.0, 1.0);
                point_dist(p, [a[0] + s * ex, a[1] + s * ey], 0.0)
            }
            Shape::Rect {
                c,
                hx,
                hy,
                cos,
                sin,
            } => {
                let [lx, ly] = to_local([p[0] - c[0], p[1] - c[1]], cos, sin);
                let qx = lx.clamp(-hx, hx);
                let qy = ly.clamp(-hy, hy);
                if qx == lx && qy == ly {
                    // Inside: push out through the nearest side.
                    let (dxs, dys) = (hx - lx.abs(), hy - ly.abs());
                    let (nlx, nly, d) = if dxs < dys {
                        (lx.signum(), 0.0, -dxs)
                    } else {
                        (0.0, ly.signum(), -dys)
                    };
                    return (d, [nlx * cos - nly * sin, nlx * sin + nly * cos]);
                }
                let wx = c[0] + qx * cos - qy * sin;
                let wy = c[1] + qx * sin + qy * cos;
                point_dist(p, [wx, wy], 0.0)
            }
        }
    }
}

/// A vector in the frame of a footprint rotated by the angle with `(cos, sin)`: shared by the ray
/// intersections and the distance of ellipses and rectangles.
#[inline]
fn to_local(v: [f64; 2], cos: f64, sin: f64) -> [f64; 2] {
    [v[0] * cos + v[1] * sin, -v[0] * sin + v[1] * cos]
}

/// Entry (clamped to 0) and exit parameters of the ray `o + t d` through the unit circle, when it
/// is hit ahead of the origin.
#[inline]
fn unit_circle_ray(o: [f64; 2], d: [f64; 2]) -> Option<(f64, f64)> {
    let a = d[0] * d[0] + d[1] * d[1];
    let b = o[0] * d[0] + o[1] * d[1];
    let c = o[0] * o[0] + o[1] * o[1] - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 || b > 0.0 && c > 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let t1 = (-b + sq) / a;
    if t1 < EPS {
        return None;
    }
    Some((((-b - sq) / a).max(0.0), t1))
}

fn point_dist(p: [f64; 2], c: [f64; 2], r: f64) -> (f64, [f64; 2]) {
    let dx = p[0] - c[0];
    let dy = p[1] - c[1];
    let n = (dx * dx + dy * dy).sqrt();
    if n < EPS {
        (-r, [1.0, 0.0])
    } else {
        (n - r, [dx / n, dy / n])
    }
}

impl Prim {
    /// Centre and radius of a circle holding the footprint, or `None` for walls (segments), which
    /// are long and few: callers treat them as always in view.
    pub fn bounding_circle(&self) -> Option<([f64; 2], f64)> {
        match self.shape {
            Shape::Circle { c, r } => Some((c, r)),
            Shape::Ellipse { c, a, b, .. } => Some((c, a.max(b))),
            Shape::Rect { c, hx, hy, .. } => Some((c, hx.hypot(hy))),
            Shape::Segment { .. } => None,
        }
    }

    /// The bearings (relative to `heading`, radians) a ray from `o` can hit this primitive at,
    /// as `(lo, hi)` with `hi - lo < pi`, or `None` when any bearing can (walls, or `o` inside).
    pub fn bearing_interval(&self, o: [f64; 2], heading: f64) -> Option<(f64, f64)> {
        let (c, r) = self.bounding_circle()?;
        let (dx, dy) = (c[0] - o[0], c[1] - o[1]);
        let dist = dx.hypot(dy);
        // A small margin keeps the bound conservative against rounding.
        let r = r * 1.001 + 1e-6;
        if dist <= r {
            return None;
        }
        let half = (r / dist).asin();
        let mid = idtrack_core::wrap_angle(dy.atan2(dx) - heading);
        Some((mid - half, mid + half))
    }
}

/// The nearest primitive hit by a ray among `prims` (indices into it), as `(index, hit)`.
#[inline]
pub fn cast_nearest(prims: &[Prim], o: [f64; 2], d: [f64; 2]) -> Option<(usize, Hit)> {
    cast_nearest_where(prims, o, d, |_| true)
}

/// [`cast_nearest`] over the primitives whose index passes `keep`.
#[inline]
pub fn cast_nearest_where(
    prims: &[Prim],
    o: [f64; 2],
    d: [f64; 2],
    keep: impl Fn(usize) -> bool,
) -> Option<(usize, Hit)> {
    let mut best: Option<(usize, Hit)> = None;
    for (i, p) in prims.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        if let Some(h) = p.shape.intersect(o, d) {
            if best.is_none_or(|(_, b)| h.t_in < b.t_in) {
                best = Some((i, h));
            }
        }
    }
    best
}

/// All hits of a ray, appended to `out` sorted by entry distance (nearest first).
pub fn cast_all(prims: &[Prim], o: [f64; 2], d: [f64; 2], out: &mut Vec<(usize, Hit)>) {
    cast_all_where(prims, o, d, out, |_| true);
}

/// [`cast_all`] over the primitives whose index passes `keep` (a cheap bound, e.g. the image
/// columns a primitive can cover), so most intersections are never computed.
#[inline]
pub fn cast_all_where(
    prims: &[Prim],
    o: [f64; 2],
    d: [f64; 2],
    out: &mut Vec<(usize, Hit)>,
    keep: impl Fn(usize) -> bool,
) {
    out.clear();
    for (i, p) in prims.iter().enumerate() {
        if !keep(i) {
            continue;
        }
        if let Some(h) = p.shape.intersect(o, d) {
            out.push((i, h));
        }
    }
    // Few hits per ray: insertion sort, no allocation.
    for i in 1..out.len() {
        let mut j = i;
        while j > 0 && out[j - 1].1.t_in > out[j].1.t_in {
            out.swap(j - 1, j);
            j -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_hit_distances_and_normal() {
        let s = Shape::circle(3.0, 0.0, 0.5);
        let h = s.intersect([0.0, 0.0], [1.0, 0.0]).unwrap();
        assert!((h.t_in - 2.5).abs() < 1e-12 && (h.t_out - 3.5).abs() < 1e-12);
        assert!((h.nx + 1.0).abs() < 1e-12 && h.ny.abs() < 1e-12);
        // Non-unit direction: t is in units of d.
        let h = s.intersect([0.0, 0.0], [2.0, 0.0]).unwrap();
        assert!((h.t_in - 1.25).abs() < 1e-12);
        // Miss, and behind the origin.
        assert!(s.intersect([0.0, 0.0], [0.0, 1.0]).is_none());
        assert!(s.intersect([0.0, 0.0], [-1.0, 0.0]).is_none());
        // Grazing at 0.4 off axis: chord half-length 0.3.
        let h = s.intersect([0.0, 0.4], [1.0, 0.0]).unwrap();
        assert!((h.t_in - 2.7).abs() < 1e-9 && (h.t_out - 3.3).abs() < 1e-9);
    }

    #[test]
    fn ellipse_matches_axes() {
        // Long axis along y (yaw 90 deg): seen from the x axis the near face is at 3 - b.
        let s = Shape::ellipse(3.0, 0.0, 0.4, 0.1, std::f64::consts::FRAC_PI_2);
        let h = s.intersect([0.0, 0.0], [1.0, 0.0]).unwrap();
        assert!((h.t_in - 2.9).abs() < 1e-9, "{h:?}");
        assert!((h.nx + 1.0).abs() < 1e-9);
        let h = s.intersect([3.0, -5.0], [0.0, 1.0]).unwrap();
        assert!((h.t_in - 4.6).abs() < 1e-9, "{h:?}");
        assert!((h.ny + 1.0).abs() < 1e-9);
    }

    #[test]
    fn segment_and_rect() {
        let w = Shape::Segment {
            a: [4.0, -1.0],
            b: [4.0, 1.0],
        };
        let h = w.intersect([0.0, 0.0], [1.0, 0.2]).unwrap();
        assert!((h.t_in - 4.0).abs() < 1e-12 && (h.nx + 1.0).abs() < 1e-12);
        // The segment ends at y = 1: at x = 4 a slope of 0.24 hits it, 0.26 passes its end.
        assert!(w.intersect([0.0, 0.0], [1.0, 0.24]).is_some());
        assert!(w.intersect([0.0, 0.0], [1.0, 0.26]).is_none());
        // A 1 x 2 rect rotated 90 deg at (5, 0): its x half-extent 0.5 lies along world y.
        let r = Shape::rect(5.0, 0.0, 0.5, 1.0, std::f64::consts::FRAC_PI_2);
        let h = r.intersect([0.0, 0.0], [1.0, 0.0]).unwrap();
        assert!(
            (h.t_in - 4.0).abs() < 1e-9 && (h.t_out - 6.0).abs() < 1e-9,
            "{h:?}"
        );
        assert!((h.nx + 1.0).abs() < 1e-9 && h.ny.abs() < 1e-9);
        let (d, n) = r.distance([5.0, 3.0]);
        assert!((d - 2.5).abs() < 1e-9 && (n[1] - 1.0).abs() < 1e-9);
        let (d, _) = r.distance([5.0, 0.0]);
        assert!(d < 0.0);
    }

    #[test]
    fn nearest_and_all_sorted() {
        let prims: Vec<Prim> = [5.0, 2.0, 8.0]
            .iter()
            .map(|&x| Prim {
                shape: Shape::circle(x, 0.0, 0.2),
                z0: 0.0,
                z1: 1.0,
                colour: [0; 3],
                owner: Owner::Clutter,
            })
            .collect();
        let (i, h) = cast_nearest(&prims, [0.0, 0.0], [1.0, 0.0]).unwrap();
        assert_eq!(i, 1);
        assert!((h.t_in - 1.8).abs() < 1e-12);
        let mut all = vec![];
        cast_all(&prims, [0.0, 0.0], [1.0, 0.0], &mut all);
        let order: Vec<usize> = all.iter().map(|(i, _)| *i).collect();
        assert_eq!(order, vec![1, 0, 2]);
    }

    #[test]
    fn bearing_interval_holds_every_hit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (mut hits, mut outside) = (0, 0);
        for _ in 0..300 {
            let (x, y) = (rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0));
            let yaw = rng.gen_range(-3.2..3.2);
            let shape = match rng.gen_range(0..3) {
                0 => Shape::circle(x, y, rng.gen_range(0.02..0.5)),
                1 => Shape::ellipse(
                    x,
                    y,
                    rng.gen_range(0.05..0.4),
                    rng.gen_range(0.05..0.4),
                    yaw,
                ),
                _ => Shape::rect(
                    x,
                    y,
                    rng.gen_range(0.02..0.8),
                    rng.gen_range(0.02..0.8),
                    yaw,
                ),
            };
            let p = Prim {
                shape,
                z0: 0.0,
                z1: 1.0,
                colour: [0; 3],
                owner: Owner::Clutter,
            };
            let o = [rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0)];
            let heading = rng.gen_range(-3.2..3.2);
            let Some((lo, hi)) = p.bearing_interval(o, heading) else {
                continue;
            };
            assert!(hi - lo < std::f64::consts::PI);
            for k in 0..720 {
                let a = k as f64 * std::f64::consts::TAU / 720.0;
                if p.shape.intersect(o, [a.cos(), a.sin()]).is_some() {
                    hits += 1;
                    let rel = idtrack_core::wrap_angle(a - heading);
                    let inside = (lo..=hi).contains(&rel)
                        || (lo..=hi).contains(&(rel + std::f64::consts::TAU))
                        || (lo..=hi).contains(&(rel - std::f64::consts::TAU));
                    outside += (!inside) as u32;
                }
            }
        }
        assert!(hits > 1000, "{hits}");
        assert_eq!(outside, 0);
    }
}
