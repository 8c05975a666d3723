//! The RGB-D camera: a 2.5D column renderer over the shared 2D ray caster.
//!
//! For each image column one 2D ray is cast (see [`crate::geom`]); every hit is a vertical
//! extrusion whose side covers a row span given by the pinhole (`v = cy + fy (h_cam - z) / Z`), and
//! whose top (when below the camera) covers the rows between its entry and exit distances. Hits are
//! drawn near to far into a list of still-free row intervals, so each pixel is written once; the
//! remaining rows are floor or ceiling, whose depth depends on the row only. The ray direction is
//! scaled to a unit forward component so the ray parameter is directly the optical depth `Z` that
//! a RealSense reports. This is exact for vertical extrusions and a camera with zero pitch.

use crate::faces::FaceSet;
use crate::geom::{cast_all, Hit, Owner, Part, Prim};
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

/// Camera renderer with its reusable buffers. Rendering is two passes: per column, the 2D ray
/// cast gives a few row spans; then rows are rasterised in memory order from those spans (no
/// per-pixel ray casting, sequential writes), and noise is added row by row from tables.
pub struct CameraRenderer {
    pub info: CameraInfo,
    cfg: CameraConfig,
    /// One row of noiseless depth (metres), reused.
    depth: Vec<f32>,
    spans: Vec<Span>,
    /// Index of each column's first span; spans of a column are sorted by row.
    col_start: Vec<usize>,
    cursor: Vec<usize>,
    hits: Vec<(usize, Hit)>,
    free: Vec<(i32, i32)>,
    free_next: Vec<(i32, i32)>,
    normal_table: Vec<f32>,
    rgb_noise: Vec<i16>,
    uniform: Vec<u16>,
    hole_row: Vec<u8>,
    /// Column ray directions: lateral factor `-(u - cx) / fx` (left positive).
    col_left: Vec<f64>,
    /// World ray direction per column of the current frame (forward component 1).
    col_dir: Vec<[f32; 2]>,
    /// Wall time of the last frame's phases, ms: column pass, rasterise, faces, rgb noise, depth.
    pub phase_ms: [f32; 5],
}

#[inline]
fn xorshift(s: &mut u32) -> u32 {
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    *s
}

impl CameraRenderer {
    pub fn new(cfg: &CameraConfig, rng: &mut ChaCha8Rng) -> CameraRenderer {
        let info = CameraInfo::from_hfov(cfg.width, cfg.height, cfg.hfov_deg.to_radians());
        let w = cfg.width as usize;
        let amp = cfg.rgb_noise.max(0.0).round() as i32;
        CameraRenderer {
            info,
            cfg: cfg.clone(),
            depth: vec![0.0; w],
            spans: Vec::with_capacity(w * 8),
            col_start: vec![0; w + 1],
            cursor: vec![0; w],
            hits: Vec::with_capacity(64),
            free: Vec::with_capacity(16),
            free_next: Vec::with_capacity(16),
            normal_table: (0..NOISE_LEN + 4096)
                .map(|_| crate::world::gauss(rng) as f32)
                .collect(),
            rgb_noise: (0..NOISE_LEN + 3 * 4096)
                .map(|_| rng.gen_range(-amp..=amp) as i16)
                .collect(),
            uniform: (0..NOISE_LEN + 4096).map(|_| rng.gen::<u16>()).collect(),
            hole_row: vec![0; w],
            col_left: (0..w).map(|u| -(u as f64 - info.cx) / info.fx).collect(),
            col_dir: vec![[0.0; 2]; w],
            phase_ms: [0.0; 5],
        }
    }

    /// Render one frame. `cam` is the camera's planar pose in the world, `height` its height.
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
        let mut pixels = vec![0u32; people.len()];
        let t0 = std::time::Instant::now();
        self.column_pass(
            cam,
            height,
            prims,
            people,
            lighting,
            &mut pixels,
            room_height,
            ceiling,
        );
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
                let lab = head_label(pi);
                let u0 = bbox.x.ceil().max(0.0) as usize;
                let u1 = ((bbox.x + bbox.w).floor() as usize).min(w - 1);
                let v0 = bbox.y.ceil().max(0.0) as usize;
                let v1 = ((bbox.y + bbox.h).floor() as usize).min(h - 1);
                let gain = b as f32;
                for u in u0..=u1 {
                    let fxn = (u as f64 - bbox.x) / bbox.w;
                    for sp in &self.spans[self.col_start[u]..self.col_start[u + 1]] {
                        if sp.label != lab {
                            continue;
                        }
                        for v in (sp.v0 as usize).max(v0)..=(sp.v1 as usize).min(v1) {
                            let fyn = (v as f64 - bbox.y) / bbox.h;
                            // An oval face, blended into the head at its rim.
                            let r2 = (2.0 * fxn - 1.0).powi(2) + (2.0 * fyn - 1.0).powi(2);
                            let alpha = ((1.0 - r2) / 0.25).clamp(0.0, 1.0) as f32;
                            if alpha <= 0.0 {
                                continue;
                            }
                            let px = photo.sample(level, fxn, fyn);
                            let i = (v * w + u) * 3;
                            for k in 0..3 {
                                let c = (px[k] * gain).clamp(0.0, 255.0);
                                rgb[i + k] = (alpha * c + (1.0 - alpha) * rgb[i + k] as f32) as u8;
                            }
                        }
                    }
                }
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

    /// Pass 1: per column, cast one 2D ray and turn its hits (near to far) into row spans.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn column_pass(
        &mut self,
        cam: Pose2D,
        hc: f64,
        prims: &[Prim],
        people: &[Person],
        lighting: &Lighting,
        pixels: &mut [u32],
        room_height: f64,
        ceiling: [u8; 3],
    ) {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let (fy, cy) = (self.info.fy, self.info.cy);
        let ceil_col = crate::world::shade(ceiling, lighting.ambient.clamp(0.5, 1.1));
        let (s, c) = cam.theta.sin_cos();
        let o = [cam.x, cam.y];
        self.spans.clear();
        for u in 0..w {
            self.col_start[u] = self.spans.len();
            let l = self.col_left[u];
            // forward + l * left, forward component 1 => t is the optical depth Z.
            let d = [c - l * s, s + l * c];
            self.col_dir[u] = [d[0] as f32, d[1] as f32];
            let dn = (d[0] * d[0] + d[1] * d[1]).sqrt();
            cast_all(prims, o, d, &mut self.hits);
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
                let v_top = cy + fy * (hc - z1) / z;
                let v_bot = cy + fy * (hc - z0) / z;
                let r0 = v_top.ceil().max(0.0) as i32;
                let r1 = (v_bot.floor() as i32).min(h as i32 - 1);
                let mut n = 0;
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
                    let v_far = cy + fy * (hc - p.z1) / hit.t_out;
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
                let split = (cy.floor() as i32).clamp(a - 1, b);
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
            // Sort this column's spans by row (few spans: insertion sort).
            let col = &mut self.spans[self.col_start[u]..];
            for i in 1..col.len() {
                let mut j = i;
                while j > 0 && col[j - 1].v0 > col[j].v0 {
                    col.swap(j - 1, j);
                    j -= 1;
                }
            }
        }
        self.col_start[w] = self.spans.len();
    }

    /// Take rows `r0..=r1` out of the free intervals of the current column, pushing a span for
    /// each free piece. Returns the number of rows claimed.
    fn claim(
        &mut self,
        r0: i32,
        r1: i32,
        kind: SpanKind,
        z: f32,
        colour: [u8; 3],
        label: u16,
    ) -> u32 {
        if r0 > r1 {
            return 0;
        }
        let mut n = 0;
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
            n += (hi - lo + 1) as u32;
        }
        std::mem::swap(&mut self.free, &mut self.free_next);
        n
    }

    /// Pass 2: rasterise rows in memory order from the column spans: colour (when `rgb` is not
    /// empty), noiseless depth and labels.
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
        let (fy, cy) = (self.info.fy as f32, self.info.cy as f32);
        let images = !rgb.is_empty();
        let floor_dark = crate::world::shade(floor, 0.88);
        let (ox, oy) = (cam.x as f32, cam.y as f32);
        // Per column: the current span and the last row it covers.
        for u in 0..w {
            self.cursor[u] = self.col_start[u];
        }
        for v in 0..h {
            let dv = v as f32 - cy;
            let inv_dv = 1.0 / dv.abs().max(1e-3);
            let floor_z = fy * hc as f32 * inv_dv;
            // Floor brightness per row, at the row's centre (light varies slowly).
            let (c0, c1) = if images && dv > 0.0 {
                let dir = self.col_dir[w / 2];
                let (x, y) = (ox + floor_z * dir[0], oy + floor_z * dir[1]);
                let b = light_at(lighting, x as f64, y as f64) as f32;
                (shade_f32(floor, b), shade_f32(floor_dark, b))
            } else {
                (floor, floor_dark)
            };
            let mut drow = std::mem::take(&mut self.depth);
            let vv = v as u16;
            let spans = &self.spans;
            let mut crow = if images {
                &mut rgb[v * w * 3..(v + 1) * w * 3]
            } else {
                &mut [][..]
            };
            for (u, (cur, d)) in self.cursor.iter_mut().zip(drow.iter_mut()).enumerate() {
                let mut ci = *cur;
                while spans[ci].v1 < vv {
                    ci += 1;
                }
                *cur = ci;
                let sp = &spans[ci];
                // Sides have constant depth; tops, floor and ceiling are planes: k / |v - cy|.
                *d = if sp.kind == SpanKind::Side {
                    sp.z
                } else {
                    sp.z * inv_dv
                };
                if images {
                    let col = if sp.kind == SpanKind::Floor {
                        let dir = self.col_dir[u];
                        let fx_ = floor_z * dir[0] + ox;
                        let fy_ = floor_z * dir[1] + oy;
                        // 0.5 m tiles; the offset keeps the truncation a floor inside the room.
                        if ((fx_ * 2.0 + 1024.0) as i32 + (fy_ * 2.0 + 1024.0) as i32) & 1 == 0 {
                            c0
                        } else {
                            c1
                        }
                    } else {
                        sp.colour
                    };
                    let (px, rest) = std::mem::take(&mut crow).split_at_mut(3);
                    px.copy_from_slice(&col);
                    crow = rest;
                }
            }
            if !depth_out.is_empty() {
                let mut hole = std::mem::take(&mut self.hole_row);
                self.depth_row(&drow, &mut hole, &mut depth_out[v * w..(v + 1) * w], seed);
                self.hole_row = hole;
            }
            self.depth = drow;
        }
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
        for u in 1..w {
            let (z, zl) = (row[u], row[u - 1]);
            if zl > z * 1.1 {
                let band = ((fb * (1.0 / z - 1.0 / zl.min(50.0))) as usize)
                    .min(40)
                    .min(u);
                hole_row[u - band..u].fill(1);
            }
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
            *o = (zn * 1000.0 + 0.5).clamp(0.0, 65535.0) as u16 * ok as u16;
        }
    }

    /// Face box (pixels) and relative yaw when the face of `person` is towards the camera,
    /// unoccluded enough and large enough; reads the label buffer of the current frame.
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
        let z = fx_ * fwd[0] + fy_ * fwd[1];
        if z < self.cfg.depth_min.max(0.2) {
            return None;
        }
        let lat = fx_ * right[0] + fy_ * right[1];
        let uc = info.cx + info.fx * lat / z;
        let vc = info.cy + info.fy * (hc - person.head_z()) / z;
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
        let lab = head_label(person.idx);
        let u0 = bbox.x.ceil().max(0.0) as i64;
        let u1 = ((bbox.x + bbox.w).floor() as i64).min(w as i64 - 1);
        let v0 = bbox.y.ceil().max(0.0) as i64;
        let v1 = ((bbox.y + bbox.h).floor() as i64).min(h as i64 - 1);
        let mut seen = 0usize;
        if u0 <= u1 && v0 <= v1 {
            for u in u0 as usize..=u1 as usize {
                for sp in &self.spans[self.col_start[u]..self.col_start[u + 1]] {
                    if sp.label == lab {
                        let a = (sp.v0 as i64).max(v0);
                        let b = (sp.v1 as i64).min(v1);
                        seen += (b - a + 1).max(0) as usize;
                    }
                }
            }
        }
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
        if s.kind == SpanKind::Side {
            s.z
        } else {
            s.z / (v as f32 - self.info.cy as f32).abs().max(1e-3)
        }
    }

    /// Owner label of pixel `(u, v)` in the last frame: 0 for the room and clutter,
    /// `1 + 8 * person + part` for people (part 0 legs, 1 torso, 2 arms, 3 neck, 4 head).
    pub fn label_at(&self, u: u32, v: u32) -> u16 {
        self.span_at(u, v).map(|s| s.label).unwrap_or(0)
    }

    fn span_at(&self, u: u32, v: u32) -> Option<&Span> {
        let u = u as usize;
        self.spans[self.col_start[u]..self.col_start[u + 1]]
            .iter()
            .find(|s| s.v0 as u32 <= v && v <= s.v1 as u32)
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
