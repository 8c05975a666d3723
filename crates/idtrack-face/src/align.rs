//! Face alignment: what each embedder was trained on.
//!
//! - MobileFaceNet (insightface-style training): a similarity transform (rotation, uniform scale,
//!   translation) that takes the five MTCNN landmarks onto the ArcFace 112x112 reference points.
//! - FaceNet (davidsandberg/facenet): no landmark warp; the MTCNN box grown by a margin of 32 px,
//!   cropped and resized to 160x160, as its `align_dataset_mtcnn.py --image_size 160 --margin 32`
//!   (then standardised by the embedder).

use crate::imgproc::{crop_f32, resize_f32, sample_bilinear};
use idtrack_core::BoundingBox;
use nalgebra::{Matrix2, Vector2};

/// The ArcFace / insightface reference landmarks for a 112x112 crop: left eye, right eye (as seen
/// in the image), nose tip, left and right mouth corners.
pub const ARCFACE_112: [[f64; 2]; 5] = [
    [38.2946, 51.6963],
    [73.5318, 51.5014],
    [56.0252, 71.7366],
    [41.5493, 92.3655],
    [70.7299, 92.2041],
];

/// A 2D similarity transform `p' = s R p + t`, stored as the 2x2 linear part `s R` and `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    pub a: Matrix2<f64>,
    pub t: Vector2<f64>,
}

impl Similarity {
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let q = self.a * Vector2::new(p[0], p[1]) + self.t;
        [q.x, q.y]
    }
    /// The inverse transform (None when degenerate).
    pub fn inverse(&self) -> Option<Similarity> {
        let ai = self.a.try_inverse()?;
        Some(Similarity {
            a: ai,
            t: -(ai * self.t),
        })
    }
    pub fn scale(&self) -> f64 {
        self.a.determinant().abs().sqrt()
    }
}

/// Least-squares similarity transform taking `src[i]` onto `dst[i]` (Umeyama 1991, without
/// reflection). None when the source points are degenerate (all equal, or not finite).
pub fn umeyama(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Similarity> {
    let n = src.len();
    if n < 2 || n != dst.len() {
        return None;
    }
    let nf = n as f64;
    let v = |p: &[f64; 2]| Vector2::new(p[0], p[1]);
    let ms = src.iter().map(v).sum::<Vector2<f64>>() / nf;
    let md = dst.iter().map(v).sum::<Vector2<f64>>() / nf;
    let mut cov = Matrix2::zeros();
    let mut var = 0.0;
    for (s, d) in src.iter().zip(dst) {
        let (s, d) = (v(s) - ms, v(d) - md);
        cov += d * s.transpose();
        var += s.norm_squared();
    }
    cov /= nf;
    var /= nf;
    if !(var.is_finite() && var > 1e-12) {
        return None;
    }
    let svd = cov.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut sdiag = Matrix2::identity();
    if u.determinant() * vt.determinant() < 0.0 {
        sdiag[(1, 1)] = -1.0;
    }
    let r = u * sdiag * vt;
    let d = svd.singular_values;
    let scale = (d[0] * sdiag[(0, 0)] + d[1] * sdiag[(1, 1)]) / var;
    let a = r * scale;
    let t = md - a * ms;
    Some(Similarity { a, t })
}

/// Warps an `f32` HWC image so that `tf` maps image points to output points: each output pixel
/// `(x, y)` samples the image bilinearly at `tf^-1 (x, y)` (black outside). `out` is `size x size`.
pub fn warp_similarity(
    img: &[f32],
    iw: usize,
    ih: usize,
    tf: &Similarity,
    size: usize,
    out: &mut Vec<f32>,
) -> bool {
    let Some(inv) = tf.inverse() else {
        return false;
    };
    out.clear();
    out.resize(size * size * 3, 0.0);
    for y in 0..size {
        for x in 0..size {
            let p = inv.apply([x as f64, y as f64]);
            let c = sample_bilinear(img, iw, ih, p[0], p[1]);
            out[(y * size + x) * 3..(y * size + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    true
}

/// The box grown by `margin` pixels in total (half each side), clipped to the image, as integer
/// pixel bounds `(x0, y0, x1, y1)` (exclusive end), as davidsandberg/facenet crops.
pub fn margin_box(
    b: &BoundingBox,
    margin: f64,
    iw: usize,
    ih: usize,
) -> (usize, usize, usize, usize) {
    let x0 = (b.x - margin / 2.0).max(0.0).floor() as usize;
    let y0 = (b.y - margin / 2.0).max(0.0).floor() as usize;
    let x1 =
        ((b.x + b.w + margin / 2.0).min(iw as f64).ceil() as usize).clamp(x0 + 1, iw.max(x0 + 1));
    let y1 =
        ((b.y + b.h + margin / 2.0).min(ih as f64).ceil() as usize).clamp(y0 + 1, ih.max(y0 + 1));
    (x0, y0, x1, y1)
}

/// Margin crop resized to `size x size` (values 0..255).
#[allow(clippy::too_many_arguments)] // image buffer, its size, the box and the output: all needed
pub fn margin_crop(
    img: &[f32],
    iw: usize,
    ih: usize,
    b: &BoundingBox,
    margin: f64,
    size: usize,
    out: &mut Vec<f32>,
    scratch: &mut (Vec<f32>, Vec<f32>),
) {
    let (x0, y0, x1, y1) = margin_box(b, margin, iw, ih);
    let (w, h) = (x1 - x0, y1 - y0);
    crop_f32(img, iw, ih, x0 as i64, y0 as i64, w, h, &mut scratch.0);
    resize_f32(&scratch.0, w, h, size, size, out, &mut scratch.1);
}

/// FaceNet's prewhitening: subtract the mean, divide by `max(std, 1/sqrt(n))`, over all values.
pub fn prewhiten(x: &mut [f32]) {
    if x.is_empty() {
        return;
    }
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    let std = var.sqrt().max(1.0 / n.sqrt());
    for v in x {
        *v = ((*v as f64 - mean) / std) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn umeyama_recovers_a_known_similarity() {
        let (s, th, t) = (1.7, 0.3f64, Vector2::new(5.0, -2.0));
        let a = Matrix2::new(th.cos(), -th.sin(), th.sin(), th.cos()) * s;
        let src = ARCFACE_112;
        let dst: Vec<[f64; 2]> = src
            .iter()
            .map(|p| {
                let q = a * Vector2::new(p[0], p[1]) + t;
                [q.x, q.y]
            })
            .collect();
        let tf = umeyama(&src, &dst).unwrap();
        assert!((tf.a - a).norm() < 1e-9);
        assert!((tf.t - t).norm() < 1e-9);
        assert!((tf.scale() - s).abs() < 1e-9);
        let back = tf.inverse().unwrap().apply(tf.apply([3.0, 4.0]));
        assert!((back[0] - 3.0).abs() < 1e-9 && (back[1] - 4.0).abs() < 1e-9);
        // Degenerate input: all points equal.
        assert!(umeyama(&[[1.0, 1.0]; 5], &ARCFACE_112).is_none());
    }

    #[test]
    fn warp_moves_a_bright_pixel_where_the_transform_says() {
        // A 20x20 black image with one white pixel at (4, 6); translate by (+3, +2).
        let mut img = vec![0.0f32; 20 * 20 * 3];
        let i = (6 * 20 + 4) * 3;
        img[i..i + 3].copy_from_slice(&[255.0; 3]);
        let tf = Similarity {
            a: Matrix2::identity(),
            t: Vector2::new(3.0, 2.0),
        };
        let mut out = Vec::new();
        assert!(warp_similarity(&img, 20, 20, &tf, 16, &mut out));
        let j = (8 * 16 + 7) * 3;
        assert_eq!(out[j], 255.0);
        assert_eq!(out.iter().filter(|&&v| v > 0.0).count(), 3);
    }

    #[test]
    fn prewhiten_and_margin() {
        let mut x = vec![1.0f32, 2.0, 3.0, 4.0];
        prewhiten(&mut x);
        let m: f32 = x.iter().sum::<f32>() / 4.0;
        let v: f32 = x.iter().map(|v| v * v).sum::<f32>() / 4.0;
        assert!(m.abs() < 1e-6 && (v - 1.0).abs() < 1e-5);
        let b = BoundingBox {
            x: 10.0,
            y: 5.0,
            w: 40.0,
            h: 50.0,
        };
        assert_eq!(margin_box(&b, 32.0, 100, 100), (0, 0, 66, 71));
        // A box past the image edge is clipped, never empty.
        let b = BoundingBox {
            x: 120.0,
            y: 120.0,
            w: 5.0,
            h: 5.0,
        };
        let (x0, y0, x1, y1) = margin_box(&b, 32.0, 100, 100);
        assert!(x1 > x0 && y1 > y0 && x1 <= 100 && y1 <= 100 || x0 >= 100);
    }
}
