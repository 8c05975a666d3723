//! Pictures of a simulation for people: a top-down map (room, clutter, people with legs and head
//! direction, laser points, robot and camera field of view), the RGB image and a colourised depth.

use crate::geom::{Owner, Part, Prim, Shape};
use crate::sim::Simulator;
use idtrack_core::{DepthImage, RgbImage};
use std::path::{Path, PathBuf};

/// A tiny raster canvas with world-to-pixel mapping.
struct Canvas {
    img: image::RgbImage,
    scale: f64,
    ox: f64,
    oy: f64,
}

impl Canvas {
    fn px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.ox + x * self.scale, self.oy - y * self.scale)
    }
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, image::Rgb(c));
        }
    }
    /// Fill every pixel whose world point satisfies `inside`, within a world bounding box.
    fn fill_world(&mut self, bb: [f64; 4], c: [u8; 3], inside: impl Fn(f64, f64) -> bool) {
        let (x0, y0) = self.px(bb[0], bb[3]);
        let (x1, y1) = self.px(bb[2], bb[1]);
        for py in y0.floor() as i64..=y1.ceil() as i64 {
            for px in x0.floor() as i64..=x1.ceil() as i64 {
                let wx = (px as f64 + 0.5 - self.ox) / self.scale;
                let wy = (self.oy - py as f64 - 0.5) / self.scale;
                if inside(wx, wy) {
                    self.put(px, py, c);
                }
            }
        }
    }
    fn line(&mut self, a: (f64, f64), b: (f64, f64), c: [u8; 3], thick: i64) {
        let (pa, pb) = (self.px(a.0, a.1), self.px(b.0, b.1));
        let n = ((pb.0 - pa.0).abs().max((pb.1 - pa.1).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let f = i as f64 / n as f64;
            let x = (pa.0 + f * (pb.0 - pa.0)).round() as i64;
            let y = (pa.1 + f * (pb.1 - pa.1)).round() as i64;
            for dx in -(thick / 2)..=(thick - 1) / 2 {
                for dy in -(thick / 2)..=(thick - 1) / 2 {
                    self.put(x + dx, y + dy, c);
                }
            }
        }
    }
    fn ring(&mut self, x: f64, y: f64, r: f64, c: [u8; 3]) {
        let w = 2.5 / self.scale;
        self.fill_world([x - r - w, y - r - w, x + r + w, y + r + w], c, |px, py| {
            let d = ((px - x).powi(2) + (py - y).powi(2)).sqrt();
            (d - r).abs() < w
        });
    }
    fn shape(&mut self, s: &Shape, c: [u8; 3]) {
        match *s {
            Shape::Circle { c: ctr, r } => {
                let r = r.max(0.5 / self.scale);
                self.fill_world(
                    [ctr[0] - r, ctr[1] - r, ctr[0] + r, ctr[1] + r],
                    c,
                    |x, y| (x - ctr[0]).powi(2) + (y - ctr[1]).powi(2) <= r * r,
                )
            }
            Shape::Ellipse {
                c: ctr,
                a,
                b,
                cos,
                sin,
            } => {
                let m = a.max(b);
                self.fill_world(
                    [ctr[0] - m, ctr[1] - m, ctr[0] + m, ctr[1] + m],
                    c,
                    |x, y| {
                        let (dx, dy) = (x - ctr[0], y - ctr[1]);
                        let lx = dx * cos + dy * sin;
                        let ly = -dx * sin + dy * cos;
                        (lx / a).powi(2) + (ly / b).powi(2) <= 1.0
                    },
                )
            }
            Shape::Segment { a, b } => self.line((a[0], a[1]), (b[0], b[1]), c, 3),
            Shape::Rect {
                c: ctr,
                hx,
                hy,
                cos,
                sin,
            } => {
                let m = (hx * hx + hy * hy).sqrt();
                self.fill_world(
                    [ctr[0] - m, ctr[1] - m, ctr[0] + m, ctr[1] + m],
                    c,
                    |x, y| {
                        let (dx, dy) = (x - ctr[0], y - ctr[1]);
                        (dx * cos + dy * sin).abs() <= hx && (-dx * sin + dy * cos).abs() <= hy
                    },
                )
            }
        }
    }
}

/// Top-down map of the current state, `size` pixels square.
pub fn top_down(sim: &Simulator, size: u32) -> image::RgbImage {
    let sc = sim.scenario();
    let margin = 12.0;
    let scale = (size as f64 - 2.0 * margin) / sc.room.width.max(sc.room.depth);
    let mut cv = Canvas {
        img: image::RgbImage::from_pixel(size, size, image::Rgb([250, 250, 247])),
        scale,
        ox: size as f64 / 2.0,
        oy: size as f64 / 2.0,
    };
    let (hw, hd) = (sc.room.width / 2.0, sc.room.depth / 2.0);
    cv.shape(&Shape::rect(0.0, 0.0, hw, hd, 0.0), [232, 226, 214]);
    // 1 m grid.
    for i in (-(hw as i64))..=(hw as i64) {
        cv.line((i as f64, -hd), (i as f64, hd), [215, 210, 200], 1);
    }
    for i in (-(hd as i64))..=(hd as i64) {
        cv.line((-hw, i as f64), (hw, i as f64), [215, 210, 200], 1);
    }
    // Clutter: tops first, then legs so the legs (the laser's view) show on top.
    let statics: &[Prim] = sim.static_prims();
    for p in statics.iter().filter(|p| p.z0 > 0.0) {
        cv.shape(&p.shape, crate::world::shade(p.colour, 1.2));
    }
    for p in statics.iter().filter(|p| p.z0 <= 0.0) {
        let c = if p.owner == Owner::Wall {
            [40, 40, 40]
        } else {
            crate::world::shade(p.colour, 0.8)
        };
        cv.shape(&p.shape, c);
    }
    // Robot and camera field of view.
    let r = sim.robot().pose;
    let hf = sim.camera_info().hfov() / 2.0;
    let cm = sim.camera_mount();
    let cam = (r.x + cm.x * r.theta.cos(), r.y + cm.x * r.theta.sin());
    for a in [-hf, hf] {
        let th = r.theta + cm.yaw + a;
        cv.line(
            cam,
            (cam.0 + 4.0 * th.cos(), cam.1 + 4.0 * th.sin()),
            [90, 140, 220],
            1,
        );
    }
    cv.shape(
        &Shape::circle(r.x, r.y, sim.robot().cfg.radius),
        sim.robot().cfg.colour,
    );
    cv.line(
        (r.x, r.y),
        (r.x + 0.4 * r.theta.cos(), r.y + 0.4 * r.theta.sin()),
        [255, 255, 255],
        3,
    );
    // People.
    let mut parts = Vec::new();
    let target = sc.target_index();
    for (i, p) in sim.people().iter().enumerate() {
        // Rings: yellow around the target, green when the camera shows the face.
        if target == Some(i) {
            cv.ring(p.x, p.y, 0.42, [240, 190, 0]);
        }
        if sim.face_boxes().get(i).is_some_and(|b| b.is_some()) {
            cv.ring(p.x, p.y, 0.34, [30, 170, 60]);
        }
        parts.clear();
        p.parts(&mut parts);
        for part in &parts {
            if let Owner::Person { part: k, .. } = part.owner {
                if k == Part::Torso {
                    cv.shape(&part.shape, part.colour);
                }
            }
        }
        for part in &parts {
            if let Owner::Person { part: k, .. } = part.owner {
                if k.is_leg() {
                    cv.shape(&part.shape, [20, 20, 20]);
                }
            }
        }
        let hy = p.head_yaw();
        cv.shape(&Shape::circle(p.x, p.y, 0.095), p.cfg.hair);
        cv.line(
            (p.x, p.y),
            (p.x + 0.45 * hy.cos(), p.y + 0.45 * hy.sin()),
            p.cfg.skin.map(|c| c / 2),
            3,
        );
    }
    // Laser points on top.
    if let Some((scan, pose)) = sim.last_scan() {
        let (pts, _) = scan.points();
        let (s, c) = pose.theta.sin_cos();
        for (_, q) in pts {
            let (x, y) = (pose.x + c * q.x - s * q.y, pose.y + s * q.x + c * q.y);
            let (px, py) = cv.px(x, y);
            for dx in -1..=0 {
                for dy in -1..=0 {
                    cv.put(px.round() as i64 + dx, py.round() as i64 + dy, [230, 0, 0]);
                }
            }
        }
    }
    cv.img
}

/// An `RgbImage` as an `image` buffer.
pub fn rgb_to_image(img: &RgbImage) -> Option<image::RgbImage> {
    image::RgbImage::from_raw(img.width, img.height, img.data.clone())
}

/// A depth image colourised (near = red/yellow, far = blue; no measurement = black).
pub fn depth_to_image(d: &DepthImage, max_m: f32) -> image::RgbImage {
    let m = d.to_metres();
    let mut out = image::RgbImage::new(d.width, d.height);
    for (i, px) in out.pixels_mut().enumerate() {
        let z = m[i];
        px.0 = if z <= 0.0 {
            [0, 0, 0]
        } else {
            turbo((z / max_m).clamp(0.0, 1.0))
        };
    }
    out
}

/// A compact rainbow colour map (red near to blue far), good enough to read depth by eye.
fn turbo(t: f32) -> [u8; 3] {
    let h = 0.7 * t; // hue 0 (red) .. 0.7 (blue)
    let x = h * 6.0;
    let f = x - x.floor();
    let (r, g, b) = match x as i32 {
        0 => (1.0, f, 0.0),
        1 => (1.0 - f, 1.0, 0.0),
        2 => (0.0, 1.0, f),
        3 => (0.0, 1.0 - f, 1.0),
        _ => (f * 0.5, 0.0, 1.0),
    };
    [(r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8]
}

/// One picture of the moment: the top-down map (480 x 480) beside the RGB image over the
/// colourised depth (each 320 x 240). Small enough for a README.
pub fn panel(
    sim: &Simulator,
    rgb: Option<&RgbImage>,
    depth: Option<&DepthImage>,
) -> image::RgbImage {
    use image::imageops::{overlay, resize, FilterType};
    let mut out = image::RgbImage::from_pixel(800, 480, image::Rgb([30, 30, 30]));
    overlay(&mut out, &top_down(sim, 480), 0, 0);
    if let Some(img) = rgb.and_then(rgb_to_image) {
        overlay(
            &mut out,
            &resize(&img, 320, 240, FilterType::Triangle),
            480,
            0,
        );
    }
    if let Some(d) = depth {
        let img = depth_to_image(d, sim.scenario().camera.depth_max as f32);
        overlay(
            &mut out,
            &resize(&img, 320, 240, FilterType::Nearest),
            480,
            240,
        );
    }
    out
}

/// Write `top_NNN.png`, `rgb_NNN.png`, `depth_NNN.png` and `panel_NNN.png` (all three in one
/// small picture) for the current state into `dir`.
pub fn write_snapshot(
    dir: &Path,
    index: usize,
    sim: &Simulator,
    rgb: Option<&RgbImage>,
    depth: Option<&DepthImage>,
) -> Result<Vec<PathBuf>, image::ImageError> {
    std::fs::create_dir_all(dir).map_err(image::ImageError::IoError)?;
    let mut written = vec![];
    let p = dir.join(format!("top_{index:03}.png"));
    top_down(sim, 640).save(&p)?;
    written.push(p);
    if let Some(img) = rgb.and_then(rgb_to_image) {
        let p = dir.join(format!("rgb_{index:03}.png"));
        img.save(&p)?;
        written.push(p);
    }
    if let Some(d) = depth {
        let p = dir.join(format!("depth_{index:03}.png"));
        depth_to_image(d, sim.scenario().camera.depth_max as f32).save(&p)?;
        written.push(p);
    }
    let p = dir.join(format!("panel_{index:03}.png"));
    panel(sim, rgb, depth).save(&p)?;
    written.push(p);
    Ok(written)
}
