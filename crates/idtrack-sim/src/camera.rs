//! The RGB-D camera: a 2.5D column renderer over the shared 2D ray caster.
//!
//! For each image column one 2D ray is cast (see [`crate::geom`]), against only the primitives
//! whose bearing interval covers the column; every hit is a vertical extrusion whose side covers
//! a row span given by the pinhole (`v = cy + fy (h_cam - z) / Z`), and whose top (when below the
//! camera) covers the rows between its entry and exit distances. Hits are drawn near to far into
//! a list of still-free row intervals, so each pixel is decided once; the remaining rows are
//! floor or ceiling, whose depth depends on the row only. The ray direction is scaled to a unit
//! forward component so the ray parameter is directly the optical depth `Z` that a RealSense
//! reports. This is exact for vertical extrusions.
//!
//! A pitched camera (the mount's `pitch_deg`) keeps the same scheme: a vertical plane through the
//! camera still holds one 2D ray's hits, the image line it projects to is slanted, and both the
//! vertical slope of a pixel's ray and the ratio of optical to forward depth depend on its row
//! only. The 2D rays are then cast in bins of lateral direction finer than a pixel and each pixel
//! reads the bin its ray falls in (at most half a bin, under half a pixel, off), with depth scaled
//! per row; the geometry is that of `idtrack_core::SensorMount::optical_to_base()`.

use crate::faces::FaceSet;
use crate::geom::{cast_all_where, Hit, Owner, Part, Prim};
use crate::scenario::{CameraConfig, Lighting};
use crate::world::{Person, HEAD_RADIUS};
use idtrack_core::{
    wrap_angle, BoundingBox, CameraInfo, DepthData, DepthImage, Pose2D, RgbImage, Stamp,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Width of the pasted face crop on the head, metres (face plus a little hair and ears).
pub const FACE_WIDTH_M: f64 = 0.19;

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

/// What the camera saw in one frame, beyond the images.
#[derive(Debug, Clone, Default)]
pub struct CameraFrame {
    pub rgb: Option<RgbImage>,
    pub depth: Option<DepthImage>,
    /// Per person: pixels showing any part of them.
    pub pixels: Vec<u32>,
    /// Per person: the face was pasted (facing, unoccluded, in view, large enough, photo present).
    pub face_visible: Vec<bool>,
    /// Per person: the face box in the image when `face_visible`.
    pub face_box: Vec<Option<BoundingBox>>,
    /// Per person: the face would have been pasted but no photo of this identity is available.
    pub face_missing: Vec<bool>,
}

fn label_of(owner: Owner) -> u16 {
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
fn head_label(idx: usize) -> u16 {
    1 + idx as u16 * 8 + 4
}

/// Per-person choice of photo, kept across frames so a face does not flicker between photos.
#[derive(Debug, Clone, Default)]
pub struct FaceEpisode {
    pub photo: Option<usize>,
    pub was_visible: bool,
    pub exposure: f64,
}

/// How a span's depth varies with the row.
#[derive(Debug, Clone, Copy, PartialEq)]
enum SpanKind {
    /// A vertical surface: constant depth.
    Side,
    /// A horizontal top (table, seat) at `k / (v - cy)`.
    Top,
    Floor,
    Ceiling,
}

/// A run of rows `v0..=v1` of one column showing one surface.
#[derive(Debug, Clone, Copy)]
struct Span {
    v0: u16,
    v1: u16,
    kind: SpanKind,
    label: u16,
    /// Depth (side) or plane constant `fy * (h_cam - z)` (top).
    z: f32,
    colour: [u8; 3],
}

/// Length of the precomputed noise tables (read from a random offset per row and frame).
const NOISE_LEN: usize = 1 << 16;

/// Row geometry of a camera tilted by `pitch` about its x axis (positive looks down, as
/// `idtrack_core::SensorMount::pitch`). A pixel `(u, v)` with `a = (u - cx) / fx`,
/// `b = (v - cy) / fy` looks along `(a, b cos p + sin p, cos p - b sin p)` in the level frame
/// (right, down, forward). Both the vertical slope and the ratio of optical depth to forward
/// distance depend on the row only, so per row: optical depth `Z = t / zl` for a point at
/// forward distance `t`, `Z = k / dv` for a horizontal plane `k = fy (h_cam - z)` below, and the
/// pixel's horizontal ray has lateral factor `-a / zl`.
#[derive(Debug, Clone, Copy)]
struct RowGeom {
    /// `fy * (b cos p + sin p)`: signed distance from the horizon in pixels (`v - cy` unpitched).
    dv: f32,
    /// `1 / zl`, `zl = cos p - b sin p` (1 unpitched).
    inv_zl: f32,
    zl: f64,
    /// Bin spacing over pixel spacing in this row, `zl_max / zl` (>= 1).
    ratio: f64,
    /// Pitched: pixel `u` reads bin `(bin_base + u * bin_step) >> 16`, i.e.
    /// `round(b0 + (u - cx) * ratio)` in 16.16 fixed point (fast, and the same everywhere).
    bin_base: i64,
    bin_step: i64,
}

/// How the 2D ray bins map to the image. Unpitched, bin `b` is column `b` (exact, the fast path);
/// pitched, bins are uniform in lateral factor, no coarser than a pixel in any row, and a pixel
/// reads bin `round(b0 + (u - cx) * ratio(v))`.
#[derive(Debug, Clone, Copy)]
struct Tilt {
    pitched: bool,
    tan: f64,
    cos: f64,
    sin: f64,
    /// Bin of lateral factor 0 (`cx` unpitched) and bins per unit of lateral factor (`fx`).
    b0: f64,
    per_l: f64,
    n_bins: usize,
}

/// Camera renderer with its reusable buffers. Rendering is two passes: per 2D ray bin (a column
/// when the camera is level), one ray cast gives a few row spans; then rows are rasterised in
/// memory order from a per-bin state that changes only where a span starts (no per-pixel ray
/// casting, sequential writes), and noise is added row by row from tables.
pub struct CameraRenderer {
    pub info: CameraInfo,
    cfg: CameraConfig,
    tilt: Tilt,
    rows: Vec<RowGeom>,
    /// Prefix sums over rows of pixels per bin (`1 / ratio`), for the ground-truth pixel counts.
    row_weight: Vec<f64>,
    /// One row of noiseless depth (metres), reused.
    depth: Vec<f32>,
    spans: Vec<Span>,
    /// Index of each bin's first span; spans of a bin are sorted by row and cover every row.
    col_start: Vec<usize>,
    /// Span starts below row 0 as `(bin, span)`, sorted by row; `ev_start[v]` is row v's first.
    events: Vec<(u32, u32)>,
    ev_start: Vec<u32>,
    hits: Vec<(usize, Hit)>,
    free: Vec<(i32, i32)>,
    free_next: Vec<(i32, i32)>,
    /// Per primitive: the bins it can cover this frame, inclusive (`(1, 0)`: none).
    prim_bins: Vec<(u32, u32)>,
    /// Per-bin state of the current row: side depth, plane constant, colour, floor flag.
    st: RowState,
    /// The state gathered per pixel of the current row (pitched camera only).
    gathered: RowState,
    normal_table: Vec<f32>,
    rgb_noise: Vec<i16>,
    uniform: Vec<u16>,
    hole_row: Vec<u8>,
    /// Lateral factor of each bin's ray, left positive (`-(u - cx) / fx` when level).
    bin_left: Vec<f64>,
    /// Wall time of the last frame's phases, ms: column pass, rasterise, faces, rgb noise, depth.
    pub phase_ms: [f32; 5],
}

/// What each bin (or pixel) shows in the current row. Depth is `a * inv_zl + k * inv_dv`: a side
/// has `k = 0`, a plane `a = 0`, so both are one multiply-add per pixel.
#[derive(Debug, Clone, Default)]
struct RowState {
    a: Vec<f32>,
    k: Vec<f32>,
    colour: Vec<u8>,
    floor: Vec<u8>,
}

impl RowState {
    fn new(n: usize) -> RowState {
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

#[inline]
fn xorshift(s: &mut u32) -> u32 {
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    *s
}

/// Fill `dst` (whole RGB pixels) with one colour.
#[inline]
fn fill3(dst: &mut [u8], c: [u8; 3]) {
    for px in dst.chunks_exact_mut(3) {
        px.copy_from_slice(&c);
    }
}

impl CameraRenderer {
    pub fn new(cfg: &CameraConfig, rng: &mut ChaCha8Rng) -> CameraRenderer {
        let info = CameraInfo::from_hfov(cfg.width, cfg.height, cfg.hfov_deg.to_radians());
        let (w, h) = (cfg.width as usize, cfg.height as usize);
        let amp = cfg.rgb_noise.max(0.0).round() as i32;
        let pitch = cfg.mount.pitch_deg.to_radians();
        let (sin, cos) = pitch.sin_cos();
        let pitched = pitch != 0.0;
        let zl_of = |v: usize| {
            if pitched {
                cos - (v as f64 - info.cy) / info.fy * sin
            } else {
                1.0
            }
        };
        let zl_max = (0..h).map(zl_of).fold(f64::MIN, f64::max);
        let zl_min = (0..h).map(zl_of).fold(f64::MAX, f64::min);
        let b0_pitched = (info.cx * zl_max / zl_min).ceil() + 2.0;
        let rows: Vec<RowGeom> = (0..h)
            .map(|v| {
                let zl = zl_of(v);
                let dv = if pitched {
                    ((v as f64 - info.cy) * cos + info.fy * sin) as f32
                } else {
                    v as f32 - info.cy as f32
                };
                let ratio = zl_max / zl;
                RowGeom {
                    dv,
                    inv_zl: (1.0 / zl) as f32,
                    zl,
                    ratio,
                    bin_base: ((b0_pitched - info.cx * ratio + 0.5) * 65536.0).round() as i64,
                    bin_step: (ratio * 65536.0).round() as i64,
                }
            })
            .collect();
        let tilt = if pitched {
            // Bins as fine as a pixel in the row where they are densest (the largest zl), wide
            // enough for the row where the image is widest (the smallest zl), plus a margin.
            let per_l = info.fx * zl_max;
            let b0 = b0_pitched;
            Tilt {
                pitched,
                tan: pitch.tan(),
                cos,
                sin,
                b0,
                per_l,
                n_bins: 2 * b0 as usize + 1,
            }
        } else {
            Tilt {
                pitched,
                tan: 0.0,
                cos: 1.0,
                sin: 0.0,
                b0: info.cx,
                per_l: info.fx,
                n_bins: w,
            }
        };
        let col_left: Vec<f64> = (0..w).map(|u| -(u as f64 - info.cx) / info.fx).collect();
        let bin_left = if pitched {
            (0..tilt.n_bins)
                .map(|b| (tilt.b0 - b as f64) / tilt.per_l)
                .collect()
        } else {
            col_left.clone()
        };
        let mut row_weight = vec![0.0; h + 1];
        for v in 0..h {
            row_weight[v + 1] = row_weight[v] + 1.0 / rows[v].ratio;
        }
        let nb = tilt.n_bins;
        CameraRenderer {
            info,
            cfg: cfg.clone(),
            tilt,
            rows,
            row_weight,
            depth: vec![0.0; w],
            spans: Vec::with_capacity(nb * 8),
            col_start: vec![0; nb + 1],
            events: Vec::with_capacity(nb * 8),
            ev_start: vec![0; h + 1],
            hits: Vec::with_capacity(64),
            free: Vec::with_capacity(16),
            free_next: Vec::with_capacity(16),
            prim_bins: Vec::with_capacity(128),
            st: RowState::new(nb),
            gathered: if pitched {
                RowState::new(w)
            } else {
                RowState::default()
            },
            normal_table: (0..NOISE_LEN + 4096)
                .map(|_| crate::world::gauss(rng) as f32)
                .collect(),
            rgb_noise: (0..NOISE_LEN + 3 * 4096)
                .map(|_| rng.gen_range(-amp..=amp) as i16)
                .collect(),
            uniform: (0..NOISE_LEN + 4096).map(|_| rng.gen::<u16>()).collect(),
            hole_row: vec![0; w],
            bin_left,
            phase_ms: [0.0; 5],
        }
    }

    /// The camera's downward tilt, radians (from the scenario's `camera.mount.pitch_deg`).
    pub fn pitch(&self) -> f64 {
        self.cfg.mount.pitch_deg.to_radians()
    }

    /// Image row of a point `num = h_cam - z` metres below the camera at forward distance `t`.
    #[inline]
    fn row_of(&self, num: f64, t: f64) -> f64 {
        let (fy, cy) = (self.info.fy, self.info.cy);
        if !self.tilt.pitched {
            return cy + fy * num / t;
        }
        // The slope s = num / t is tan(pitch + atan b): invert for b.
        let s = num / t;
        let den = 1.0 + s * self.tilt.tan;
        if den <= 1e-9 {
            // Beyond 90 degrees from the optical axis: off the image on that side.
            return if s < 0.0 {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            };
        }
        cy + fy * (s - self.tilt.tan) / den
    }

    /// The 2D ray bin that pixel `(u, v)` reads.
    #[inline]
    fn bin_of(&self, u: usize, v: usize) -> usize {
        if !self.tilt.pitched {
            return u;
        }
        let rg = &self.rows[v];
        (((rg.bin_base + u as i64 * rg.bin_step) >> 16).max(0) as usize).min(self.tilt.n_bins - 1)
    }

    /// Render one frame. `cam` is the camera's planar pose in the world, `height` its height; the
    /// pitch comes from the camera's mount in the scenario.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        stamp: Stamp,
        cam: Pose2D,
        height: f64,
        room_height: f64,
        floor: [u8; 3],
        ceiling: [u8; 3],
        prims: &[Prim],
        people: &[Person],
        lighting: &Lighting,
        faces: &FaceSet,
        episodes: &mut [FaceEpisode],
        rng: &mut ChaCha8Rng,
    ) -> CameraFrame {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let images = self.cfg.images;
        let mut weights = vec![0f64; people.len()];
        let t0 = std::time::Instant::now();
        self.column_pass(
            cam,
            height,
            prims,
            people,
            lighting,
            &mut weights,
            room_height,
            ceiling,
        );
        let pixels: Vec<u32> = weights.iter().map(|&x| x.round() as u32).collect();
        let t1 = std::time::Instant::now();
        let mut rgb = Vec::new();
        let mut depth = Vec::new();
        let mut seed = rng.gen::<u32>() | 1;
        if images {
            rgb = vec![0u8; w * h * 3];
            if self.cfg.depth {
                depth = vec![0u16; w * h];
            }
            self.rasterise(
                &mut rgb, &mut depth, &mut seed, cam, height, floor, lighting,
            );
        }
        let t2 = std::time::Instant::now();

        // Faces.
        let n_people = people.len();
        let mut face_visible = vec![false; n_people];
        let mut face_box = vec![None; n_people];
        let mut face_missing = vec![false; n_people];
        let info = self.info;
        let (s, c) = cam.theta.sin_cos();
        let o = [cam.x, cam.y];
        for (pi, person) in people.iter().enumerate() {
            let ep = &mut episodes[pi];
            let Some((bbox, _rel)) = self.face_geometry(person, o, [c, s], [s, -c], height, &info)
            else {
                ep.was_visible = false;
                continue;
            };
            let photos = faces.for_name(&person.cfg.name);
            if photos.is_empty() {
                face_missing[pi] = true;
                ep.was_visible = false;
                continue;
            }
            if !ep.was_visible || ep.photo.is_none() {
                ep.photo = Some(photos[rng.gen_range(0..photos.len())]);
                ep.exposure = 0.85 + 0.3 * rng.gen::<f64>();
            }
            ep.was_visible = true;
            face_visible[pi] = true;
            face_box[pi] = Some(bbox);
            if images {
                let photo = &faces.faces[ep.photo.unwrap()];
                let b = light_at(lighting, person.x, person.y) * ep.exposure;
                // Dim light: a real camera's longer exposure and noise blur the face.
                let blur = if b < 0.55 {
                    2
                } else if b < 0.8 {
                    1
                } else {
                    0
                };
                let level = photo.level_for(bbox.h, blur);
                let gain = b as f32;
                let (u0, u1, v0, v1) = box_pixels(&bbox, w, h);
                self.for_label_pixels(head_label(pi), u0, u1, v0, v1, |u, v| {
                    let fxn = (u as f64 - bbox.x) / bbox.w;
                    let fyn = (v as f64 - bbox.y) / bbox.h;
                    // An oval face, blended into the head at its rim.
                    let r2 = (2.0 * fxn - 1.0).powi(2) + (2.0 * fyn - 1.0).powi(2);
                    let alpha = ((1.0 - r2) / 0.25).clamp(0.0, 1.0) as f32;
                    if alpha <= 0.0 {
                        return;
                    }
                    let px = photo.sample(level, fxn, fyn);
                    let i = (v * w + u) * 3;
                    for k in 0..3 {
                        let c = (px[k] * gain).clamp(0.0, 255.0);
                        rgb[i + k] = (alpha * c + (1.0 - alpha) * rgb[i + k] as f32) as u8;
                    }
                });
            }
        }

        let mut frame = CameraFrame {
            rgb: None,
            depth: None,
            pixels,
            face_visible,
            face_box,
            face_missing,
        };
        let t3 = std::time::Instant::now();
        let mut t4 = t3;
        if images {
            self.add_rgb_noise(&mut rgb, &mut seed);
            t4 = std::time::Instant::now();
            frame.rgb = Some(RgbImage {
                stamp,
                width: w as u32,
                height: h as u32,
                data: rgb,
            });
            if self.cfg.depth {
                frame.depth = Some(DepthImage {
                    stamp,
                    width: w as u32,
                    height: h as u32,
                    data: DepthData::U16Mm(depth),
                });
            }
        }
        let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f32() * 1e3;
        self.phase_ms = [
            ms(t0, t1),
            ms(t1, t2),
            ms(t2, t3),
            ms(t3, t4),
            ms(t4, std::time::Instant::now()),
        ];
        frame
    }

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
    fn column_pass(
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
                let (mut z0, mut z1) = (p.z0, p.z1);
                if let (
                    Owner::Person {
                        part: Part::Head, ..
                    },
                    crate::geom::Shape::Circle { r, .. },
                ) = (p.owner, p.shape)
                {
                    // Round the head: lower its top and raise its chin towards the silhouette's
                    // sides (s = 1 through the axis, 0 at the rim).
                    let s = ((hit.t_out - hit.t_in) * dn / (2.0 * r)).clamp(0.0, 1.0);
                    let round = 1.0 - s.sqrt();
                    z1 -= 0.08 * round;
                    z0 += 0.05 * round;
                }
                let v_top = self.row_of(hc - z1, z);
                let v_bot = self.row_of(hc - z0, z);
                let r0 = v_top.ceil().max(0.0) as i32;
                let r1 = (v_bot.floor() as i32).min(h as i32 - 1);
                let mut n = 0.0;
                if r0 <= r1 {
                    let mut colour = p.colour;
                    let mut split = r0 - 1;
                    if let Owner::Person {
                        idx,
                        part: Part::Head,
                    } = p.owner
                    {
                        // The front of the head is skin below the hairline, the back is hair.
                        let person = &people[idx as usize];
                        let hy = person.head_yaw();
                        if hit.nx * hy.cos() + hit.ny * hy.sin() > 0.2 {
                            colour = person.cfg.skin;
                            split = ((v_top + 0.3 * (v_bot - v_top)) as i32).min(r1);
                        }
                    }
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
    fn rasterise(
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

    /// Sensor noise on the colour image, from a table at a random offset per row.
    #[inline(never)]
    fn add_rgb_noise(&self, rgb: &mut [u8], seed: &mut u32) {
        if self.cfg.rgb_noise <= 0.0 {
            return;
        }
        let row_len = self.cfg.width as usize * 3;
        for row in rgb.chunks_exact_mut(row_len) {
            let off = (xorshift(seed) as usize) % NOISE_LEN;
            let noise = &self.rgb_noise[off..off + row_len];
            for (p, &n) in row.iter_mut().zip(noise) {
                *p = (*p as i16 + n).clamp(0, 255) as u8;
            }
        }
    }

    /// One row of depth as a RealSense gives it: 16-bit millimetres, noise growing with Z^2,
    /// the stereo shadow beside near objects, speckle holes (more far away), 0 outside the valid
    /// range.
    ///
    /// The shadow: the D435 computes depth in its left imager, so just left of a foreground
    /// object's left edge the background is seen by one imager only and has no depth; the band is
    /// `fx * B * (1/Z_near - 1/Z_far)` pixels wide.
    fn depth_row(&self, row: &[f32], hole_row: &mut [u8], out: &mut [u16], seed: &mut u32) {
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
        let normal = &self.normal_table[o1..o1 + w];
        let uni = &self.uniform[o2..o2 + w];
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

    /// Call `f(u, v)` for every pixel of the box `u0..=u1, v0..=v1` that shows label `lab`.
    fn for_label_pixels(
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

    /// Where a point `fwd_m` metres ahead (level), `right_m` to the right and `down_m` below the
    /// camera lands in the pitched optical frame: `(x, y, z)` (right, down, forward).
    #[inline]
    fn level_to_optical(&self, right_m: f64, down_m: f64, fwd_m: f64) -> (f64, f64, f64) {
        let (c, s) = (self.tilt.cos, self.tilt.sin);
        (right_m, c * down_m - s * fwd_m, s * down_m + c * fwd_m)
    }

    /// Face box (pixels) and relative yaw when the face of `person` is towards the camera,
    /// unoccluded enough and large enough; reads the spans of the current frame.
    fn face_geometry(
        &self,
        person: &Person,
        o: [f64; 2],
        fwd: [f64; 2],
        right: [f64; 2],
        hc: f64,
        info: &CameraInfo,
    ) -> Option<(BoundingBox, f64)> {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let hy = person.head_yaw();
        let to_cam = (o[1] - person.y).atan2(o[0] - person.x);
        let rel = wrap_angle(hy - to_cam);
        if rel.abs() > self.cfg.face_max_yaw_deg.to_radians() {
            return None;
        }
        let fx_ = person.x + HEAD_RADIUS * hy.cos() - o[0];
        let fy_ = person.y + HEAD_RADIUS * hy.sin() - o[1];
        let (lat, down, z) = self.level_to_optical(
            fx_ * right[0] + fy_ * right[1],
            hc - person.head_z(),
            fx_ * fwd[0] + fy_ * fwd[1],
        );
        if z < self.cfg.depth_min.max(0.2) {
            return None;
        }
        let uc = info.cx + info.fx * lat / z;
        let vc = info.cy + info.fy * down / z;
        let bw = info.fx * FACE_WIDTH_M * rel.cos().max(0.3) / z;
        let bh = info.fy * FACE_WIDTH_M * 1.3 / z;
        if bw < self.cfg.face_min_px {
            return None;
        }
        let bbox = BoundingBox {
            x: uc - bw / 2.0,
            y: vc - bh / 2.0,
            w: bw,
            h: bh,
        };
        let (u0, u1, v0, v1) = box_pixels(&bbox, w, h);
        let mut seen = 0usize;
        self.for_label_pixels(head_label(person.idx), u0, u1, v0, v1, |_, _| seen += 1);
        // The head is a cylinder narrower than the box at the corners: compare with the ellipse.
        let area = std::f64::consts::FRAC_PI_4 * bw * bh;
        if (seen as f64) < self.cfg.face_min_visible * area {
            return None;
        }
        Some((bbox, rel))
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

    fn span_at(&self, u: u32, v: u32) -> Option<&Span> {
        if u >= self.cfg.width || v >= self.cfg.height || self.spans.is_empty() {
            return None;
        }
        let b = self.bin_of(u as usize, v as usize);
        self.spans[self.col_start[b]..self.col_start[b + 1]]
            .iter()
            .find(|s| s.v0 as u32 <= v && v <= s.v1 as u32)
    }
}

/// The whole pixels inside a box, clipped to the image: `(u0, u1, v0, v1)` inclusive (empty when
/// `u0 > u1` or `v0 > v1`).
fn box_pixels(b: &BoundingBox, w: usize, h: usize) -> (usize, usize, usize, usize) {
    let u0 = b.x.ceil().max(0.0) as usize;
    let v0 = b.y.ceil().max(0.0) as usize;
    let u1 = (b.x + b.w).floor();
    let v1 = (b.y + b.h).floor();
    if u1 < 0.0 || v1 < 0.0 {
        return (1, 0, 1, 0);
    }
    (u0, (u1 as usize).min(w - 1), v0, (v1 as usize).min(h - 1))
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
