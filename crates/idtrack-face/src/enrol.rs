//! Enrolling people into a [`Gallery`] from photos: one embedding per photo, of its largest face
//! (a portrait may show other people behind the one enrolled).

use crate::{EmbedderKind, FaceNet, FacePipeline, Gallery, MobileFaceNet};
use anyhow::{bail, Context, Result};
use idtrack_core::Stamp;
use std::path::{Path, PathBuf};

/// Whether `p` names a photo enrolment reads (`.jpg`, `.jpeg`, `.png`, any case).
pub fn is_image(p: &Path) -> bool {
    p.extension()
        .map(|e| {
            let e = e.to_string_lossy().to_lowercase();
            ["jpg", "jpeg", "png"].contains(&e.as_str())
        })
        .unwrap_or(false)
}

fn sorted_dir(p: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(p)
        .with_context(|| format!("{}: cannot read folder", p.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    v.sort();
    Ok(v)
}

/// The `<name>/` subfolders of `dir` that hold photos, each with its photos, sorted by name.
pub fn labelled_folder(dir: &Path) -> Result<Vec<(String, Vec<PathBuf>)>> {
    let mut out = Vec::new();
    for d in sorted_dir(dir)? {
        if d.is_dir() {
            let name = d
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            let imgs: Vec<PathBuf> = sorted_dir(&d)?
                .into_iter()
                .filter(|f| is_image(f))
                .collect();
            if !imgs.is_empty() {
                out.push((name, imgs));
            }
        }
    }
    if out.is_empty() {
        bail!(
            "{}: no `<name>/` subfolders with .jpg/.png images",
            dir.display()
        );
    }
    Ok(out)
}

/// The length of the embeddings `kind` makes (a new gallery's dimension).
pub fn embedding_dim(kind: EmbedderKind) -> usize {
    match kind {
        EmbedderKind::MobileFaceNet => MobileFaceNet::DIM,
        EmbedderKind::FaceNet => FaceNet::DIM,
    }
}

/// What enrolling one person did.
#[derive(Debug, Clone, PartialEq)]
pub struct Enrolled {
    pub name: String,
    pub images: usize,
    /// Embeddings added to the gallery (0: none of the photos showed a face; not enrolled).
    pub enrolled: usize,
    /// Photos in which no face was found (skipped).
    pub no_face: Vec<PathBuf>,
}

/// The embedding of the largest face in `img`, or `None` when it shows no face.
pub fn largest_face_embedding(
    pipe: &mut FacePipeline,
    img: &idtrack_core::RgbImage,
) -> Result<Option<Vec<f32>>> {
    Ok(pipe
        .analyse(img)?
        .into_iter()
        .max_by(|a, b| a.0.bbox.area().total_cmp(&b.0.bbox.area()))
        .map(|(_, e)| e))
}

/// The embedding of the largest face of each of `images`, and the images without a face.
pub fn embed_largest(
    pipe: &mut FacePipeline,
    images: &[PathBuf],
) -> Result<(Vec<Vec<f32>>, Vec<PathBuf>)> {
    let mut embeddings = Vec::new();
    let mut no_face = Vec::new();
    for p in images {
        let img = crate::imgproc::load_rgb(p, Stamp::ZERO)?;
        match largest_face_embedding(pipe, &img)? {
            Some(e) => embeddings.push(e),
            None => no_face.push(p.clone()),
        }
    }
    Ok((embeddings, no_face))
}

/// Enrol `name` from `images` (the largest face of each) into `gallery`.
pub fn enrol(
    pipe: &mut FacePipeline,
    gallery: &mut Gallery,
    name: &str,
    images: &[PathBuf],
) -> Result<Enrolled> {
    let (embeddings, no_face) = embed_largest(pipe, images)?;
    let enrolled = if embeddings.is_empty() {
        0
    } else {
        gallery.add(name, embeddings)?
    };
    Ok(Enrolled {
        name: name.to_string(),
        images: images.len(),
        enrolled,
        no_face,
    })
}

/// Enrol every `<name>/` subfolder of `dir` ([`labelled_folder`]) into `gallery`.
pub fn enrol_folder(
    pipe: &mut FacePipeline,
    gallery: &mut Gallery,
    dir: &Path,
) -> Result<Vec<Enrolled>> {
    labelled_folder(dir)?
        .into_iter()
        .map(|(name, imgs)| enrol(pipe, gallery, &name, &imgs))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_labelled_folder_lists_people_with_photos_in_order() {
        let d = tempfile::tempdir().unwrap();
        for (person, files) in [
            ("bob", vec!["b.PNG", "a.jpg", "notes.txt"]),
            ("alice", vec!["x.jpeg"]),
            ("empty", vec!["readme.md"]),
        ] {
            std::fs::create_dir(d.path().join(person)).unwrap();
            for f in files {
                std::fs::write(d.path().join(person).join(f), b"").unwrap();
            }
        }
        std::fs::write(d.path().join("loose.jpg"), b"").unwrap();
        let got = labelled_folder(d.path()).unwrap();
        let names: Vec<(&str, Vec<String>)> = got
            .iter()
            .map(|(n, f)| {
                let files = f
                    .iter()
                    .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
                    .collect();
                (n.as_str(), files)
            })
            .collect();
        assert_eq!(
            names,
            [
                ("alice", vec!["x.jpeg".to_string()]),
                ("bob", vec!["a.jpg".to_string(), "b.PNG".to_string()])
            ]
        );
        let none = tempfile::tempdir().unwrap();
        let e = labelled_folder(none.path()).unwrap_err().to_string();
        assert!(e.contains("no `<name>/` subfolders"), "{e}");
    }
}
