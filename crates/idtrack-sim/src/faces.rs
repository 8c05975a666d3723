//! Real face photos pasted onto the simulated people's heads, and the photos their identities are
//! enrolled from.
//!
//! The crop boxes live in `assets/faces.toml`; the photos are the repository's `data/faces/` and are
//! compiled into the binary ([`FaceSet::embedded`], [`enrolment_photos`]), so an installed `idtrack`
//! needs no data folder. [`FaceSet::from_dir`] reads the same layout from another folder. A set that
//! lacks a photo is an error, never a silent plain head: only [`FaceSet::plain_heads`] asks for those.

use serde::Deserialize;
use std::path::Path;

/// The photos `assets/faces.toml` names, by their path below `data/faces/`.
const PASTED_PHOTOS: [(&str, &[u8]); 9] = [
    (
        "extra/obama-240p.jpg",
        include_bytes!("../../../data/faces/extra/obama-240p.jpg"),
    ),
    (
        "extra/obama-480p.jpg",
        include_bytes!("../../../data/faces/extra/obama-480p.jpg"),
    ),
    (
        "extra/obama3.jpg",
        include_bytes!("../../../data/faces/extra/obama3.jpg"),
    ),
    (
        "extra/two_people.jpg",
        include_bytes!("../../../data/faces/extra/two_people.jpg"),
    ),
    (
        "knn_examples/test/alex_lacamoire1.jpg",
        include_bytes!("../../../data/faces/knn_examples/test/alex_lacamoire1.jpg"),
    ),
    (
        "knn_examples/test/johnsnow_test1.jpg",
        include_bytes!("../../../data/faces/knn_examples/test/johnsnow_test1.jpg"),
    ),
    (
        "knn_examples/test/kit_with_rose.jpg",
        include_bytes!("../../../data/faces/knn_examples/test/kit_with_rose.jpg"),
    ),
    (
        "knn_examples/test/obama1.jpg",
        include_bytes!("../../../data/faces/knn_examples/test/obama1.jpg"),
    ),
    (
        "knn_examples/test/obama_and_biden.jpg",
        include_bytes!("../../../data/faces/knn_examples/test/obama_and_biden.jpg"),
    ),
];

/// The enrolment photos of `data/faces/knn_examples/train/<name>/`: (name, file, bytes).
const ENROLMENT_PHOTOS: [(&str, &str, &[u8]); 9] = [
    (
        "alex_lacamoire",
        "img1.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/alex_lacamoire/img1.jpg"),
    ),
    (
        "biden",
        "biden.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/biden/biden.jpg"),
    ),
    (
        "biden",
        "biden2.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/biden/biden2.jpg"),
    ),
    (
        "kit_harington",
        "john1.jpeg",
        include_bytes!("../../../data/faces/knn_examples/train/kit_harington/john1.jpeg"),
    ),
    (
        "kit_harington",
        "john2.jpeg",
        include_bytes!("../../../data/faces/knn_examples/train/kit_harington/john2.jpeg"),
    ),
    (
        "obama",
        "obama.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/obama/obama.jpg"),
    ),
    (
        "obama",
        "obama2.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/obama/obama2.jpg"),
    ),
    (
        "rose_leslie",
        "img1.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/rose_leslie/img1.jpg"),
    ),
    (
        "rose_leslie",
        "img2.jpg",
        include_bytes!("../../../data/faces/knn_examples/train/rose_leslie/img2.jpg"),
    ),
];

/// One enrolment photo of a simulated identity (the repository's `knn_examples/train/<name>/<file>`).
#[derive(Debug, Clone)]
pub struct EnrolmentPhoto {
    pub name: &'static str,
    pub file: &'static str,
    pub image: image::RgbImage,
}

/// The built-in enrolment photos, sorted by name then file (the order `idtrack face enroll
/// --folder data/faces/knn_examples/train` reads them in).
///
/// # Errors
/// An embedded photo that does not decode (a broken build; a test decodes them all).
pub fn enrolment_photos() -> Result<Vec<EnrolmentPhoto>, FacePhotoError> {
    ENROLMENT_PHOTOS
        .iter()
        .map(|&(name, file, bytes)| {
            let image = decode(bytes, &format!("knn_examples/train/{name}/{file}"), None)?;
            Ok(EnrolmentPhoto { name, file, image })
        })
        .collect()
}

/// The identities the built-in photos can enrol, sorted.
pub fn enrolled_names() -> Vec<String> {
    let mut names: Vec<String> = ENROLMENT_PHOTOS
        .iter()
        .map(|(n, _, _)| n.to_string())
        .collect();
    names.dedup();
    names
}

/// Why a face photo set could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FacePhotoError {
    #[error(
        "{path}: cannot read face photo: {reason} (--faces-dir must hold the layout of the \
         repository's data/faces/: knn_examples/test/ and extra/; without --faces-dir the \
         built-in photos are used)"
    )]
    Unreadable { path: String, reason: String },
    #[error(
        "{photo}: face box {bbox:?} is outside the {width}x{height} photo (assets/faces.toml)"
    )]
    BoxOutside {
        photo: String,
        bbox: [u32; 4],
        width: u32,
        height: u32,
    },
    #[error(
        "no face photo of `{name}` in the face set ({source_desc}); the simulator would draw a \
         plain head where the camera should show their face. Give --faces-dir a folder with a \
         photo of them listed in crates/idtrack-sim/assets/faces.toml, or use the built-in set"
    )]
    NoPhotoOf { name: String, source_desc: String },
}

fn decode(bytes: &[u8], path: &str, dir: Option<&Path>) -> Result<image::RgbImage, FacePhotoError> {
    image::load_from_memory(bytes)
        .map(|i| i.to_rgb8())
        .map_err(|e| FacePhotoError::Unreadable {
            path: dir.map_or_else(
                || format!("built-in {path}"),
                |d| d.join(path).display().to_string(),
            ),
            reason: e.to_string(),
        })
}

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
    /// Photo path below `data/faces/`.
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
    /// Where the photos came from (for messages).
    pub source: String,
    /// Heads without a photo are drawn plain on purpose (tests of the camera alone); otherwise a
    /// scenario person without a photo is an error ([`FaceSet::check_covers`]).
    pub plain_heads: bool,
}

impl FaceSet {
    /// No photos: every head is drawn plain, on purpose.
    pub fn plain_heads() -> FaceSet {
        FaceSet {
            source: "plain heads, no photos".into(),
            plain_heads: true,
            ..Default::default()
        }
    }

    /// The photos built into the binary (the repository's `data/faces/`).
    ///
    /// # Errors
    /// An embedded photo that does not decode, or a box outside its photo (a broken build).
    pub fn embedded() -> Result<FaceSet, FacePhotoError> {
        FaceSet::build("built-in photos (data/faces)".into(), |path| {
            let bytes = PASTED_PHOTOS
                .iter()
                .find(|(p, _)| *p == path)
                .map(|(_, b)| *b)
                .ok_or_else(|| FacePhotoError::Unreadable {
                    path: format!("built-in {path}"),
                    reason: "not built into this binary (faces.toml and PASTED_PHOTOS disagree)"
                        .into(),
                })?;
            decode(bytes, path, None)
        })
    }

    /// The photos of `assets/faces.toml` read from `dir`, a folder laid out as the repository's
    /// `data/faces/` (`knn_examples/test/...`, `extra/...`).
    ///
    /// # Errors
    /// A listed photo that is missing or unreadable (the error names the file), or a box outside it.
    pub fn from_dir(dir: &Path) -> Result<FaceSet, FacePhotoError> {
        FaceSet::build(dir.display().to_string(), |path| {
            let full = dir.join(path);
            let bytes = std::fs::read(&full).map_err(|e| FacePhotoError::Unreadable {
                path: full.display().to_string(),
                reason: e.to_string(),
            })?;
            decode(&bytes, path, Some(dir))
        })
    }

    fn build(
        source: String,
        mut read: impl FnMut(&str) -> Result<image::RgbImage, FacePhotoError>,
    ) -> Result<FaceSet, FacePhotoError> {
        let file: FacesFile =
            toml::from_str(FACES_TOML).expect("assets/faces.toml is checked by a test");
        let mut set = FaceSet {
            source,
            ..Default::default()
        };
        let mut cache: Vec<(String, image::RgbImage)> = Vec::new();
        for e in file.face {
            if !cache.iter().any(|(p, _)| *p == e.photo) {
                let img = read(&e.photo)?;
                cache.push((e.photo.clone(), img));
            }
            let img = &cache
                .iter()
                .find(|(p, _)| *p == e.photo)
                .expect("just inserted")
                .1;
            let [x, y, w, h] = e.bbox;
            if x + w > img.width() || y + h > img.height() || w < 4 || h < 4 {
                return Err(FacePhotoError::BoxOutside {
                    photo: e.photo,
                    bbox: e.bbox,
                    width: img.width(),
                    height: img.height(),
                });
            }
            let crop = image::imageops::crop_imm(img, x, y, w, h).to_image();
            set.faces.push(FacePhoto::new(e.name, e.photo, crop));
        }
        Ok(set)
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

    /// Every one of `names` has a photo, unless this set draws plain heads on purpose.
    ///
    /// # Errors
    /// The first name without a photo.
    pub fn check_covers<'a>(
        &self,
        names: impl IntoIterator<Item = &'a str>,
    ) -> Result<(), FacePhotoError> {
        if self.plain_heads {
            return Ok(());
        }
        for name in names {
            if self.for_name(name).is_empty() {
                return Err(FacePhotoError::NoPhotoOf {
                    name: name.to_string(),
                    source_desc: self.source.clone(),
                });
            }
        }
        Ok(())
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
    fn a_folder_without_the_photos_is_an_error_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("idtrack-no-faces-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let err = FaceSet::from_dir(&dir).unwrap_err().to_string();
        assert!(err.contains(&dir.display().to_string()), "{err}");
        assert!(
            err.contains("knn_examples/test/") || err.contains("extra/"),
            "{err}"
        );
        assert!(err.contains("--faces-dir"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_corrupt_photo_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("idtrack-bad-faces-{}", std::process::id()));
        for (path, bytes) in PASTED_PHOTOS {
            let p = dir.join(path);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            let cut = if path.ends_with("obama1.jpg") {
                100
            } else {
                bytes.len()
            };
            std::fs::write(&p, &bytes[..cut]).unwrap();
        }
        let err = FaceSet::from_dir(&dir).unwrap_err().to_string();
        assert!(err.contains("obama1.jpg"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_repository_folder_and_the_built_in_photos_agree() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/faces");
        let a = FaceSet::from_dir(&dir).unwrap();
        let b = FaceSet::embedded().unwrap();
        assert_eq!(a.faces.len(), b.faces.len());
        for (x, y) in a.faces.iter().zip(&b.faces) {
            assert_eq!((&x.name, &x.photo), (&y.name, &y.photo));
            assert_eq!(x.crop, y.crop);
        }
        // Every photo built in is listed in faces.toml and the other way round.
        let f: FacesFile = toml::from_str(FACES_TOML).unwrap();
        let mut listed: Vec<&str> = f.face.iter().map(|e| e.photo.as_str()).collect();
        listed.sort();
        listed.dedup();
        let built: Vec<&str> = PASTED_PHOTOS.iter().map(|(p, _)| *p).collect();
        assert_eq!(listed, built);
    }

    #[test]
    fn enrolment_photos_are_the_train_folder() {
        let root =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/faces/knn_examples/train");
        let photos = enrolment_photos().unwrap();
        let mut on_disk: Vec<(String, String)> = Vec::new();
        for person in std::fs::read_dir(&root).unwrap() {
            let person = person.unwrap();
            for f in std::fs::read_dir(person.path()).unwrap() {
                on_disk.push((
                    person.file_name().to_string_lossy().into(),
                    f.unwrap().file_name().to_string_lossy().into(),
                ));
            }
        }
        on_disk.sort();
        let built: Vec<(String, String)> = photos
            .iter()
            .map(|p| (p.name.to_string(), p.file.to_string()))
            .collect();
        assert_eq!(built, on_disk);
        for p in &photos {
            let disk = image::open(root.join(p.name).join(p.file))
                .unwrap()
                .to_rgb8();
            assert_eq!(disk, p.image, "{}/{}", p.name, p.file);
        }
        assert_eq!(
            enrolled_names(),
            [
                "alex_lacamoire",
                "biden",
                "kit_harington",
                "obama",
                "rose_leslie"
            ]
        );
    }

    #[test]
    fn a_set_missing_an_identity_says_so() {
        let set = FaceSet::embedded().unwrap();
        set.check_covers(["obama", "biden"]).unwrap();
        let err = set
            .check_covers(["obama", "nobody"])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`nobody`") && err.contains("built-in"),
            "{err}"
        );
        FaceSet::plain_heads().check_covers(["nobody"]).unwrap();
    }

    #[test]
    fn real_photos_load_with_boxes_inside() {
        let s = FaceSet::embedded().unwrap();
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
