//! Real face photos pasted onto the simulated people's heads.
//!
//! The crop boxes live in `assets/faces.toml` (embedded); the photos are read at run time from the
//! shared data directory and never copied into the repo. Missing photos are listed, not fatal: the
//! camera then draws a plain head for that identity.

use serde::Deserialize;
use std::path::{Path, PathBuf};

const FACES_TOML: &str = include_str!("../assets/faces.toml");

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FaceEntry {
    name: String,
    photo: String,
    #[serde(rename = "box")]
    bbox: [u32; 4],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FacesFile {
    face: Vec<FaceEntry>,
}

/// One face crop with a pyramid of halved copies (coarser levels double as blur).
#[derive(Debug, Clone)]
pub struct FacePhoto {
    pub name: String,
    /// Photo path relative to the shared directory.
    pub photo: String,
    /// The crop, at most [`MAX_CROP_H`] pixels tall.
    pub crop: image::RgbImage,
    mips: Vec<image::RgbImage>,
}

/// Crops are stored at most this tall: larger than a face ever appears at 0.5 m in a 640x480 frame.
pub const MAX_CROP_H: u32 = 192;

impl FacePhoto {
    fn new(name: String, photo: String, crop: image::RgbImage) -> FacePhoto {
        let crop = if crop.height() > MAX_CROP_H {
            let w = (crop.width() as f64 * MAX_CROP_H as f64 / crop.height() as f64)
                .round()
                .max(1.0) as u32;
            image::imageops::resize(&crop, w, MAX_CROP_H, image::imageops::FilterType::Triangle)
        } else {
            crop
        };
        let mut mips = vec![crop.clone()];
        while mips.last().unwrap().height() >= 8 && mips.last().unwrap().width() >= 8 {
            let l = mips.last().unwrap();
            let (w, h) = (l.width() / 2, l.height() / 2);
            mips.push(image::imageops::resize(
                l,
                w,
                h,
                image::imageops::FilterType::Triangle,
            ));
        }
        FacePhoto {
            name,
            photo,
            crop,
            mips,
        }
    }

    /// Height over width of the crop.
    pub fn aspect(&self) -> f64 {
        self.crop.height() as f64 / self.crop.width() as f64
    }

    /// The pyramid level to sample for a face drawn `target_h` pixels tall, `blur` levels coarser.
    pub fn level_for(&self, target_h: f64, blur: usize) -> usize {
        let mut l = 0;
        while l + 1 < self.mips.len() && self.mips[l + 1].height() as f64 >= target_h {
            l += 1;
        }
        (l + blur).min(self.mips.len() - 1)
    }

    /// Bilinear sample of level `level` at normalised coordinates (0..1, 0..1).
    #[inline]
    pub fn sample(&self, level: usize, fx: f64, fy: f64) -> [f32; 3] {
        let m = &self.mips[level];
        let (w, h) = (m.width() as f64, m.height() as f64);
        let x = (fx * w - 0.5).clamp(0.0, w - 1.0);
        let y = (fy * h - 0.5).clamp(0.0, h - 1.0);
        let (x0, y0) = (x.floor() as u32, y.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(m.width() - 1), (y0 + 1).min(m.height() - 1));
        let (ax, ay) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let p = |x: u32, y: u32| m.get_pixel(x, y).0;
        let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
        let mut out = [0f32; 3];
        for k in 0..3 {
            let top = a[k] as f32 * (1.0 - ax) + b[k] as f32 * ax;
            let bot = c[k] as f32 * (1.0 - ax) + d[k] as f32 * ax;
            out[k] = top * (1.0 - ay) + bot * ay;
        }
        out
    }
}

/// All face crops available to the camera.
#[derive(Debug, Clone, Default)]
pub struct FaceSet {
    pub faces: Vec<FacePhoto>,
    /// Photos listed in `faces.toml` that could not be read (path and reason).
    pub missing: Vec<String>,
    /// Where the photos were looked for.
    pub dir: PathBuf,
}

impl FaceSet {
    /// No photos: every head is drawn plain.
    pub fn empty() -> FaceSet {
        FaceSet::default()
    }

    /// Load every crop of `assets/faces.toml` from `shared_dir` (the directory holding `data/`).
    /// Never fails: unreadable photos are listed in `missing`.
    pub fn load(shared_dir: &Path) -> FaceSet {
        let file: FacesFile =
            toml::from_str(FACES_TOML).expect("assets/faces.toml is checked by a test");
        let mut set = FaceSet {
            dir: shared_dir.to_path_buf(),
            ..Default::default()
        };
        let mut cache: Vec<(String, Option<image::RgbImage>)> = Vec::new();
        for e in file.face {
            if !cache.iter().any(|(p, _)| *p == e.photo) {
                let path = shared_dir.join(&e.photo);
                let img = match image::open(&path) {
                    Ok(i) => Some(i.to_rgb8()),
                    Err(err) => {
                        set.missing.push(format!("{}: {err}", path.display()));
                        None
                    }
                };
                cache.push((e.photo.clone(), img));
            }
            let Some(img) = cache
                .iter()
                .find(|(p, _)| *p == e.photo)
                .and_then(|(_, i)| i.as_ref())
            else {
                continue;
            };
            let [x, y, w, h] = e.bbox;
            if x + w > img.width() || y + h > img.height() || w < 4 || h < 4 {
                set.missing.push(format!(
                    "{}: box {:?} is outside the {}x{} photo",
                    e.photo,
                    e.bbox,
                    img.width(),
                    img.height()
                ));
                continue;
            }
            let crop = image::imageops::crop_imm(img, x, y, w, h).to_image();
            set.faces.push(FacePhoto::new(e.name, e.photo, crop));
        }
        set
    }

    /// Indices of the crops of identity `name`.
    pub fn for_name(&self, name: &str) -> Vec<usize> {
        self.faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.name == name)
            .map(|(i, _)| i)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_toml_parses_and_names_known_identities() {
        let f: FacesFile = toml::from_str(FACES_TOML).unwrap();
        let names = [
            "alex_lacamoire",
            "biden",
            "kit_harington",
            "obama",
            "rose_leslie",
        ];
        for n in names {
            assert!(f.face.iter().any(|e| e.name == n), "no photo for {n}");
        }
        // Enrolment photos must never be pasted.
        assert!(f.face.iter().all(|e| !e.photo.contains("/train/")));
    }

    #[test]
    fn missing_dir_is_listed_not_fatal() {
        let s = FaceSet::load(Path::new("/nonexistent-shared"));
        assert!(s.faces.is_empty());
        assert!(!s.missing.is_empty());
    }

    #[test]
    fn real_photos_load_with_boxes_inside() {
        let Some(_) =
            idtrack_core::testdata::shared_file("data/faces/knn_examples/test/obama1.jpg")
        else {
            return;
        };
        let s = FaceSet::load(&idtrack_core::testdata::shared_dir());
        assert!(s.missing.is_empty(), "{:?}", s.missing);
        assert_eq!(s.faces.len(), 12);
        for f in &s.faces {
            assert!(f.crop.height() <= MAX_CROP_H);
            let a = f.aspect();
            assert!((1.0..1.6).contains(&a), "{}: aspect {a}", f.photo);
            // A face crop is not a flat colour.
            let px: Vec<_> = f.crop.pixels().map(|p| p.0[0] as f64).collect();
            let mean = px.iter().sum::<f64>() / px.len() as f64;
            let var = px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64;
            assert!(var > 100.0, "{}: flat crop", f.photo);
        }
    }
}
