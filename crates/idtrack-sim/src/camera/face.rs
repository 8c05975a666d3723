//! Faces and heads: how a head is drawn (rounded, skin in front below the hairline, hair
//! behind), when a face shows, and pasting a photo onto it.

use super::spans::head_label;
use super::{light_at, CameraRenderer};
use crate::faces::FaceSet;
use crate::geom::{Hit, Owner, Part, Prim, Shape};
use crate::scenario::Lighting;
use crate::world::{Person, HEAD_RADIUS};
use idtrack_core::{wrap_angle, BoundingBox, CameraInfo, Pose2D};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Width of the pasted face crop on the head, metres (face plus a little hair and ears).
pub const FACE_WIDTH_M: f64 = 0.19;

/// Per-person choice of photo, kept across frames so a face does not flicker between photos.
#[derive(Debug, Clone, Default)]
pub struct FaceEpisode {
    pub photo: Option<usize>,
    pub was_visible: bool,
    pub exposure: f64,
}

/// Height range `(z0, z1)` drawn for the primitive hit by a ray of direction length `dn`: its own,
/// except a head, which is rounded: its top lowered and its chin raised towards the silhouette's
/// sides (`s` = 1 through the axis, 0 at the rim).
pub(super) fn drawn_extent(p: &Prim, hit: &Hit, dn: f64) -> (f64, f64) {
    let (mut z0, mut z1) = (p.z0, p.z1);
    if let (
        Owner::Person {
            part: Part::Head, ..
        },
        Shape::Circle { r, .. },
    ) = (p.owner, p.shape)
    {
        let s = ((hit.t_out - hit.t_in) * dn / (2.0 * r)).clamp(0.0, 1.0);
        let round = 1.0 - s.sqrt();
        z1 -= 0.08 * round;
        z0 += 0.05 * round;
    }
    (z0, z1)
}

/// Colour of the side of the primitive hit, and the last row (`r0 - 1`: none) drawn in the
/// primitive's own colour above it. The front of a head is skin below the hairline (rows
/// `v_top..v_bot` of the head, `r0..=r1` of them visible), the back is hair.
pub(super) fn side_colour(
    p: &Prim,
    hit: &Hit,
    people: &[Person],
    v_top: f64,
    v_bot: f64,
    r0: i32,
    r1: i32,
) -> ([u8; 3], i32) {
    let mut colour = p.colour;
    let mut split = r0 - 1;
    if let Owner::Person {
        idx,
        part: Part::Head,
    } = p.owner
    {
        let person = &people[idx as usize];
        let hy = person.head_yaw();
        if hit.nx * hy.cos() + hit.ny * hy.sin() > 0.2 {
            colour = person.cfg.skin;
            split = ((v_top + 0.3 * (v_bot - v_top)) as i32).min(r1);
        }
    }
    (colour, split)
}

/// Per person: face shown, its box, face due but no photo of that identity.
type FaceFlags = (Vec<bool>, Vec<Option<BoundingBox>>, Vec<bool>);

impl CameraRenderer {
    /// Decide per person whether the face shows in this frame (from the spans just cast) and,
    /// when `rgb` is being rendered, paste the episode's photo onto the head's pixels: lit as
    /// the person stands, blurred in dim light, blended in at the rim of an oval.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn paste_faces(
        &self,
        rgb: &mut [u8],
        cam: Pose2D,
        height: f64,
        people: &[Person],
        lighting: &Lighting,
        faces: &FaceSet,
        episodes: &mut [FaceEpisode],
        rng: &mut ChaCha8Rng,
    ) -> FaceFlags {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let images = self.cfg.images;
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

        (face_visible, face_box, face_missing)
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
