//! Small image operations the pipeline needs: resampling, crops, loading files of any colour type.

use anyhow::{bail, Context, Result};
use idtrack_core::{RgbImage, Stamp};
use std::path::Path;

/// Separable resampling weights along one axis: for each destination index, the first source index
/// and the weights of consecutive source samples.
#[derive(Debug, Clone, Default)]
struct AxisWeights {
    start: Vec<usize>,
    len: Vec<usize>,
    w: Vec<f32>,
    offs: Vec<usize>,
}

/// Area averaging when shrinking (as OpenCV's `INTER_AREA`, which the MTCNN reference uses) and
/// bilinear interpolation (pixel centres aligned) when enlarging.
fn axis_weights(src: usize, dst: usize) -> AxisWeights {
    let mut a = AxisWeights::default();
    let scale = dst as f64 / src as f64;
    for i in 0..dst {
        a.offs.push(a.w.len());
        if scale < 1.0 {
            let lo = i as f64 / scale;
            let hi = ((i + 1) as f64 / scale).min(src as f64);
            let s0 = lo.floor() as usize;
            let s1 = (hi.ceil() as usize).min(src).max(s0 + 1);
            a.start.push(s0);
            a.len.push(s1 - s0);
            for s in s0..s1 {
                let ov = (hi.min((s + 1) as f64) - lo.max(s as f64)).max(0.0);
                a.w.push((ov * scale) as f32);
            }
        } else {
            let x = ((i as f64 + 0.5) / scale - 0.5).clamp(0.0, (src - 1) as f64);
            let x0 = x.floor() as usize;
            let f = (x - x0 as f64) as f32;
            if x0 + 1 < src {
                a.start.push(x0);
                a.len.push(2);
                a.w.push(1.0 - f);
                a.w.push(f);
            } else {
                a.start.push(x0);
                a.len.push(1);
                a.w.push(1.0);
            }
        }
    }
    a
}

/// Resizes a 3-channel `f32` image (HWC, `sw x sh`) to `dw x dh` into `out` (HWC). `tmp` is scratch.
pub fn resize_f32(
    src: &[f32],
    sw: usize,
    sh: usize,
    dw: usize,
    dh: usize,
    out: &mut Vec<f32>,
    tmp: &mut Vec<f32>,
) {
    debug_assert_eq!(src.len(), sw * sh * 3);
    let wx = axis_weights(sw, dw);
    let wy = axis_weights(sh, dh);
    // Horizontal pass: sh x dw.
    tmp.clear();
    tmp.resize(sh * dw * 3, 0.0);
    for y in 0..sh {
        let row = &src[y * sw * 3..(y + 1) * sw * 3];
        let orow = &mut tmp[y * dw * 3..(y + 1) * dw * 3];
        for x in 0..dw {
            let (s0, n, o) = (wx.start[x], wx.len[x], wx.offs[x]);
            let mut acc = [0f32; 3];
            for k in 0..n {
                let w = wx.w[o + k];
                let p = &row[(s0 + k) * 3..(s0 + k) * 3 + 3];
                acc[0] += w * p[0];
                acc[1] += w * p[1];
                acc[2] += w * p[2];
            }
            orow[x * 3..x * 3 + 3].copy_from_slice(&acc);
        }
    }
    // Vertical pass: dh x dw.
    out.clear();
    out.resize(dh * dw * 3, 0.0);
    for y in 0..dh {
        let (s0, n, o) = (wy.start[y], wy.len[y], wy.offs[y]);
        let orow = &mut out[y * dw * 3..(y + 1) * dw * 3];
        for k in 0..n {
            let w = wy.w[o + k];
            let r = &tmp[(s0 + k) * dw * 3..(s0 + k + 1) * dw * 3];
            for (d, s) in orow.iter_mut().zip(r) {
                *d += w * s;
            }
        }
    }
}

/// The image as `f32` HWC values in 0..255.
pub fn to_f32(img: &RgbImage, out: &mut Vec<f32>) {
    out.clear();
    out.extend(img.data.iter().map(|&b| b as f32));
}

/// A crop of rows `y0..y0+h` and columns `x0..x0+w` (may extend past the image: zero there), as
/// `f32` HWC.
#[allow(clippy::too_many_arguments)] // image buffer, its size, the window and the output
pub fn crop_f32(
    img: &[f32],
    iw: usize,
    ih: usize,
    x0: i64,
    y0: i64,
    w: usize,
    h: usize,
    out: &mut Vec<f32>,
) {
    out.clear();
    out.resize(w * h * 3, 0.0);
    for r in 0..h {
        let sy = y0 + r as i64;
        if sy < 0 || sy >= ih as i64 {
            continue;
        }
        let cx0 = x0.max(0);
        let cx1 = (x0 + w as i64).min(iw as i64);
        if cx1 <= cx0 {
            continue;
        }
        let s = (sy as usize * iw + cx0 as usize) * 3;
        let n = (cx1 - cx0) as usize * 3;
        let d = (r * w + (cx0 - x0) as usize) * 3;
        out[d..d + n].copy_from_slice(&img[s..s + n]);
    }
}

/// Bilinear sample of an `f32` HWC image at (x, y) in pixel coordinates (0 outside the image).
#[inline]
pub fn sample_bilinear(img: &[f32], iw: usize, ih: usize, x: f64, y: f64) -> [f32; 3] {
    let x0 = x.floor();
    let y0 = y.floor();
    let fx = (x - x0) as f32;
    let fy = (y - y0) as f32;
    let (x0, y0) = (x0 as i64, y0 as i64);
    let mut acc = [0f32; 3];
    for (dy, wy) in [(0i64, 1.0 - fy), (1, fy)] {
        let yy = y0 + dy;
        if yy < 0 || yy >= ih as i64 || wy == 0.0 {
            continue;
        }
        for (dx, wx) in [(0i64, 1.0 - fx), (1, fx)] {
            let xx = x0 + dx;
            if xx < 0 || xx >= iw as i64 || wx == 0.0 {
                continue;
            }
            let i = (yy as usize * iw + xx as usize) * 3;
            let w = wx * wy;
            acc[0] += w * img[i];
            acc[1] += w * img[i + 1];
            acc[2] += w * img[i + 2];
        }
    }
    acc
}

/// Largest photo [`load_rgb`] decodes, in pixels: a 48 Mpx phone photo passes. A compressed file
/// can declare any size (a 400 KB PNG can hold 20000 x 20000 grey pixels), and the pipeline holds
/// the image as RGB and as f32, so the budget is checked on the declared size before decoding.
pub const MAX_PHOTO_PIXELS: u64 = 50_000_000;
/// Largest width or height [`load_rgb`] accepts.
pub const MAX_PHOTO_SIDE: u32 = 16384;
/// Largest buffer the decoder may allocate (a 50 Mpx 16-bit RGBA photo is 400 MB).
const MAX_DECODE_ALLOC: u64 = MAX_PHOTO_PIXELS * 8;

/// Loads an image file of any colour type (grey, grey+alpha, RGBA, 16-bit) as 8-bit RGB. Alpha is
/// dropped (composited on black would darken faces; the colour channels are kept as they are).
/// Images over [`MAX_PHOTO_PIXELS`] or [`MAX_PHOTO_SIDE`] are an error naming the file, found
/// from the header before any pixel is decoded.
pub fn load_rgb(path: &Path, stamp: Stamp) -> Result<RgbImage> {
    use image::ImageDecoder;
    let mut reader = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot open", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_PHOTO_SIDE);
    limits.max_image_height = Some(MAX_PHOTO_SIDE);
    limits.max_alloc = Some(MAX_DECODE_ALLOC);
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(|e| too_big_or(path, e))?;
    let (w, h) = decoder.dimensions();
    if w as u64 * h as u64 > MAX_PHOTO_PIXELS {
        bail!(
            "{}: image of {w} x {h} pixels is over the limit of {MAX_PHOTO_PIXELS} pixels",
            path.display()
        );
    }
    let img = image::DynamicImage::from_decoder(decoder).map_err(|e| too_big_or(path, e))?;
    let rgb = img.to_rgb8();
    let (w, h) = rgb.dimensions();
    if w == 0 || h == 0 {
        bail!("{}: image is empty ({w}x{h})", path.display());
    }
    Ok(RgbImage {
        stamp,
        width: w,
        height: h,
        data: rgb.into_raw(),
    })
}

/// A decoder error naming the file; for a limit, what the limits are.
fn too_big_or(path: &Path, e: image::ImageError) -> anyhow::Error {
    match e {
        image::ImageError::Limits(l) => anyhow::anyhow!(
            "{}: image is over the size limit (at most {MAX_PHOTO_SIDE} pixels a side, {MAX_PHOTO_PIXELS} pixels): {l}",
            path.display()
        ),
        e => anyhow::Error::new(e).context(format!("{}: not a decodable image", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_resize_averages_and_bilinear_keeps_constants() {
        // 4x1 -> 2x1 by area: pairs average.
        let src: Vec<f32> = [0.0, 10.0, 20.0, 30.0]
            .iter()
            .flat_map(|&v| [v, v, v])
            .collect();
        let (mut out, mut tmp) = (Vec::new(), Vec::new());
        resize_f32(&src, 4, 1, 2, 1, &mut out, &mut tmp);
        assert!(
            (out[0] - 5.0).abs() < 1e-4 && (out[3] - 25.0).abs() < 1e-4,
            "{out:?}"
        );
        // Non-integer shrink keeps a constant image constant.
        let c = vec![7.0f32; 7 * 5 * 3];
        resize_f32(&c, 7, 5, 3, 2, &mut out, &mut tmp);
        assert!(out.iter().all(|v| (v - 7.0).abs() < 1e-4), "{out:?}");
        resize_f32(&c, 7, 5, 20, 11, &mut out, &mut tmp);
        assert!(out.iter().all(|v| (v - 7.0).abs() < 1e-4));
    }

    #[test]
    fn crop_pads_with_zero() {
        let img: Vec<f32> = (0..2 * 2 * 3).map(|v| v as f32 + 1.0).collect();
        let mut out = Vec::new();
        crop_f32(&img, 2, 2, -1, 0, 3, 1, &mut out);
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        crop_f32(&img, 2, 2, 5, 5, 2, 2, &mut out);
        assert!(out.iter().all(|&v| v == 0.0));
    }

    /// A PNG that is only a header: IHDR for `w` x `h` 8-bit grey, an empty IDAT, IEND.
    fn png_header(w: u32, h: u32) -> Vec<u8> {
        fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
            out.extend_from_slice(&(data.len() as u32).to_be_bytes());
            let start = out.len();
            out.extend_from_slice(kind);
            out.extend_from_slice(data);
            let crc = crc32fast::hash(&out[start..]);
            out.extend_from_slice(&crc.to_be_bytes());
        }
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = Vec::new();
        ihdr.extend_from_slice(&w.to_be_bytes());
        ihdr.extend_from_slice(&h.to_be_bytes());
        ihdr.extend_from_slice(&[8, 0, 0, 0, 0]); // 8-bit grey, deflate, no filter, no interlace
        chunk(&mut out, b"IHDR", &ihdr);
        chunk(&mut out, b"IDAT", &[]);
        chunk(&mut out, b"IEND", &[]);
        out
    }

    #[test]
    fn oversized_photos_are_refused_from_the_header() {
        let dir = tempfile::tempdir().unwrap();
        // 20000 x 20000 over a side, 12000 x 12000 (144 Mpx) under the side limit but over the
        // pixel budget.
        for (w, h) in [(20000, 20000), (12000, 12000), (16384, 16384)] {
            let p = dir.path().join(format!("bomb_{w}.png"));
            std::fs::write(&p, png_header(w, h)).unwrap();
            let e = format!("{:#}", load_rgb(&p, Stamp::ZERO).unwrap_err());
            assert!(
                e.contains(&format!("bomb_{w}.png")) && e.contains("limit"),
                "{w}x{h}: {e}"
            );
        }
        // Under the limits, the same header fails as a broken image, not as a size.
        let p = dir.path().join("small.png");
        std::fs::write(&p, png_header(64, 64)).unwrap();
        let e = format!("{:#}", load_rgb(&p, Stamp::ZERO).unwrap_err());
        assert!(e.contains("small.png") && !e.contains("limit"), "{e}");
        // A real small image loads.
        let p = dir.path().join("ok.png");
        image::GrayImage::from_pixel(5, 3, image::Luma([9]))
            .save(&p)
            .unwrap();
        let img = load_rgb(&p, Stamp::ZERO).unwrap();
        assert_eq!((img.width, img.height, img.data[0]), (5, 3, 9));
    }
}
