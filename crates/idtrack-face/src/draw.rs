//! Drawing recognised faces as in the paper's Figure 2: a box per face, its name and score on a
//! label above it, the landmarks as dots. Text uses DejaVu Sans from the system (Debian's
//! `fonts-dejavu-core`) or `$IDTRACK_FONT`; without a font the labels are left out, boxes still drawn.

use crate::RecognisedFace;
use ab_glyph::{Font, FontVec, PxScale, ScaleFont};
use idtrack_core::RgbImage;

/// Where DejaVu Sans is looked for, after `$IDTRACK_FONT`.
pub const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// The label font, if one is found.
pub fn load_font() -> Option<FontVec> {
    let mut paths: Vec<String> = std::env::var("IDTRACK_FONT").into_iter().collect();
    paths.extend(FONT_PATHS.iter().map(|s| s.to_string()));
    paths
        .iter()
        .find_map(|p| FontVec::try_from_vec(std::fs::read(p).ok()?).ok())
}

fn fill(img: &mut RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: [u8; 3]) {
    let (w, h) = (img.width as i64, img.height as i64);
    for y in y0.max(0)..y1.min(h) {
        for x in x0.max(0)..x1.min(w) {
            img.put(x as u32, y as u32, c);
        }
    }
}

fn blend(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3], a: f32) {
    if x < 0 || y < 0 || x >= img.width as i64 || y >= img.height as i64 || a <= 0.0 {
        return;
    }
    let p = img.get(x as u32, y as u32);
    let a = a.min(1.0);
    let mix = |i: usize| (p[i] as f32 * (1.0 - a) + c[i] as f32 * a).round() as u8;
    img.put(x as u32, y as u32, [mix(0), mix(1), mix(2)]);
}

/// Draws `text` with its top-left at (x, y); returns its width in pixels.
pub fn draw_text(
    img: &mut RgbImage,
    font: &FontVec,
    px: f32,
    x: f32,
    y: f32,
    text: &str,
    c: [u8; 3],
) -> f32 {
    let sf = font.as_scaled(PxScale::from(px));
    let mut pen = x;
    let baseline = y + sf.ascent();
    let mut prev = None;
    for ch in text.chars() {
        let id = sf.glyph_id(ch);
        if let Some(p) = prev {
            pen += sf.kern(p, id);
        }
        let g = id.with_scale_and_position(sf.scale(), ab_glyph::point(pen, baseline));
        if let Some(o) = font.outline_glyph(g) {
            let bb = o.px_bounds();
            o.draw(|gx, gy, a| {
                blend(
                    img,
                    bb.min.x as i64 + gx as i64,
                    bb.min.y as i64 + gy as i64,
                    c,
                    a,
                )
            });
        }
        pen += sf.h_advance(id);
        prev = Some(id);
    }
    pen - x
}

/// A copy of `img` with the faces drawn: green for known people, red for unknown.
pub fn draw_faces(img: &RgbImage, faces: &[RecognisedFace], font: Option<&FontVec>) -> RgbImage {
    let mut out = img.clone();
    let scale = (img.width.max(img.height) as f32 / 640.0).max(1.0);
    let t = (2.0 * scale).round() as i64;
    for f in faces {
        let known = f.name != idtrack_core::UNKNOWN;
        let c = if known { [40, 220, 60] } else { [230, 40, 40] };
        let b = f.detection.bbox;
        let (x0, y0, x1, y1) = (
            b.x as i64,
            b.y as i64,
            (b.x + b.w) as i64,
            (b.y + b.h) as i64,
        );
        fill(&mut out, x0 - t, y0 - t, x1 + t, y0, c);
        fill(&mut out, x0 - t, y1, x1 + t, y1 + t, c);
        fill(&mut out, x0 - t, y0, x0, y1, c);
        fill(&mut out, x1, y0, x1 + t, y1, c);
        for l in f.detection.landmarks {
            fill(
                &mut out,
                l[0] as i64 - t,
                l[1] as i64 - t,
                l[0] as i64 + t,
                l[1] as i64 + t,
                [255, 200, 0],
            );
        }
        if let Some(font) = font {
            let px = 16.0 * scale;
            let label = format!("{} {:.2}", f.name, f.score);
            let sf = font.as_scaled(PxScale::from(px));
            let tw: f32 = label.chars().map(|ch| sf.h_advance(sf.glyph_id(ch))).sum();
            let lh = (sf.ascent() - sf.descent()).ceil() as i64 + 4;
            let ly = if y0 - t - lh >= 0 {
                y0 - t - lh
            } else {
                y1 + t
            };
            fill(
                &mut out,
                x0 - t,
                ly,
                x0 - t + tw.ceil() as i64 + 6,
                ly + lh,
                c,
            );
            draw_text(
                &mut out,
                font,
                px,
                (x0 - t + 3) as f32,
                (ly + 2) as f32,
                &label,
                [0, 0, 0],
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FaceDetection;
    use idtrack_core::{BoundingBox, Stamp};

    #[test]
    fn draws_box_and_label_inside_image_bounds() {
        let img = RgbImage::new(Stamp::ZERO, 100, 80);
        let f = RecognisedFace {
            detection: FaceDetection {
                bbox: BoundingBox {
                    x: 30.0,
                    y: 30.0,
                    w: 40.0,
                    h: 40.0,
                },
                score: 0.99,
                landmarks: [[40.0, 45.0]; 5],
            },
            name: "alice".into(),
            score: 0.8,
            nearest: Some("alice".into()),
        };
        // A face partly outside the image must not panic.
        let g = RecognisedFace {
            detection: FaceDetection {
                bbox: BoundingBox {
                    x: 90.0,
                    y: -10.0,
                    w: 40.0,
                    h: 40.0,
                },
                ..f.detection
            },
            name: "unknown".into(),
            ..f.clone()
        };
        let font = load_font();
        let out = draw_faces(&img, &[f, g], font.as_ref());
        assert_eq!(out.get(29, 50), [40, 220, 60]);
        assert_eq!(out.get(50, 50), [0, 0, 0]);
        if font.is_some() {
            // Label background above the box.
            assert_eq!(out.get(29, 20), [40, 220, 60]);
        }
    }
}
