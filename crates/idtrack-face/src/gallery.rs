//! The gallery of enrolled people and the classifier that names a face or calls it unknown.
//!
//! A gallery stores embeddings only, never images. On disk it is a small versioned container:
//! magic `IDTKGALL`, format version (u32 LE), payload length (u64 LE), SHA-256 of the payload, then
//! the payload as JSON. It is written to a temporary file in the same directory with owner-only
//! permissions and renamed over the old one, so a crash never leaves half a gallery.

use crate::embed::{cosine, l2_normalise, EmbedderKind};
use anyhow::{bail, Context, Result};
use idtrack_core::UNKNOWN;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

pub const GALLERY_MAGIC: &[u8; 8] = b"IDTKGALL";
pub const GALLERY_VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 8 + 32;

/// How a face is compared with a person's enrolled embeddings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ClassifierKind {
    /// Best cosine similarity over all of the person's samples (default: robust to one person
    /// enrolled in several poses or lighting conditions).
    #[default]
    NearestNeighbour,
    /// Cosine similarity to the normalised mean of the person's samples.
    Centroid,
}

/// The default `unknown` threshold (cosine similarity) per embedder, used until
/// `idtrack face threshold --write` stores one chosen from data. Values measured on the shared
/// face set (see docs/face.md): same-person pairs score well above, different people below.
pub fn default_threshold(kind: EmbedderKind) -> f32 {
    match kind {
        EmbedderKind::MobileFaceNet => 0.45,
        EmbedderKind::FaceNet => 0.55,
    }
}

/// The enrolled people: name -> L2-normalised embeddings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gallery {
    pub embedder: EmbedderKind,
    pub dim: usize,
    /// Similarity below which a face is `unknown`; `None` = [`default_threshold`].
    pub threshold: Option<f32>,
    #[serde(default)]
    pub classifier: ClassifierKind,
    pub people: BTreeMap<String, Vec<Vec<f32>>>,
}

/// A classification: the best person, its score, and whether it passed the threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Match {
    /// The enrolled name, or [`UNKNOWN`] below the threshold (or with an empty gallery).
    pub name: String,
    /// Best similarity (also for unknown faces, to show how close they came).
    pub score: f32,
    /// The best enrolled name whatever the threshold.
    pub nearest: Option<String>,
}

impl Gallery {
    pub fn new(embedder: EmbedderKind, dim: usize) -> Self {
        Gallery {
            embedder,
            dim,
            threshold: None,
            classifier: ClassifierKind::default(),
            people: BTreeMap::new(),
        }
    }

    pub fn threshold(&self) -> f32 {
        self.threshold
            .unwrap_or_else(|| default_threshold(self.embedder))
    }

    /// Adds embeddings for `name` (normalised here). Names are trimmed; `unknown` and empty names
    /// are refused, as are vectors of the wrong length or with non-finite values.
    pub fn add(
        &mut self,
        name: &str,
        embeddings: impl IntoIterator<Item = Vec<f32>>,
    ) -> Result<usize> {
        let name = name.trim();
        if name.is_empty() || name == UNKNOWN {
            bail!("gallery: person name `{name}` is not allowed");
        }
        let mut n = 0;
        for mut e in embeddings {
            if e.len() != self.dim {
                bail!(
                    "gallery: embedding for `{name}` has {} values, gallery has {}",
                    e.len(),
                    self.dim
                );
            }
            if e.iter().any(|v| !v.is_finite()) {
                bail!("gallery: embedding for `{name}` has non-finite values");
            }
            l2_normalise(&mut e);
            self.people.entry(name.to_string()).or_default().push(e);
            n += 1;
        }
        Ok(n)
    }

    /// Removes a person; returns how many embeddings went with them.
    pub fn forget(&mut self, name: &str) -> Option<usize> {
        self.people.remove(name.trim()).map(|v| v.len())
    }

    /// Similarity of `e` to one person under the gallery's classifier.
    pub fn similarity(&self, samples: &[Vec<f32>], e: &[f32]) -> f32 {
        match self.classifier {
            ClassifierKind::NearestNeighbour => samples
                .iter()
                .map(|s| cosine(s, e))
                .fold(f32::NEG_INFINITY, f32::max),
            ClassifierKind::Centroid => {
                let mut c = vec![0f32; self.dim];
                for s in samples {
                    c.iter_mut().zip(s).for_each(|(a, b)| *a += b);
                }
                l2_normalise(&mut c);
                cosine(&c, e)
            }
        }
    }

    /// Names a (normalised) embedding.
    pub fn classify(&self, e: &[f32]) -> Match {
        let mut best: Option<(&str, f32)> = None;
        for (name, samples) in &self.people {
            if samples.is_empty() {
                continue;
            }
            let s = self.similarity(samples, e);
            let better = match best {
                None => true,
                Some((_, b)) => s > b,
            };
            if better {
                best = Some((name, s));
            }
        }
        match best {
            Some((n, s)) => Match {
                name: if s >= self.threshold() {
                    n.to_string()
                } else {
                    UNKNOWN.to_string()
                },
                score: s,
                nearest: Some(n.to_string()),
            },
            None => Match {
                name: UNKNOWN.to_string(),
                score: 0.0,
                nearest: None,
            },
        }
    }

    /// Serialises to the container format.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let payload = serde_json::to_vec(self)?;
        let mut out = Vec::with_capacity(HEADER + payload.len());
        out.extend_from_slice(GALLERY_MAGIC);
        out.extend_from_slice(&GALLERY_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&Sha256::digest(&payload));
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Parses the container format; `source` names the file in errors.
    pub fn from_bytes(b: &[u8], source: &str) -> Result<Self> {
        if b.len() < 8 || &b[..8] != GALLERY_MAGIC {
            bail!("{source}: not an idtrack face gallery (bad magic; expected a file written by `idtrack face enroll`)");
        }
        if b.len() < HEADER {
            bail!("{source}: gallery file is truncated (header incomplete)");
        }
        let version = u32::from_le_bytes(b[8..12].try_into().expect("4 bytes"));
        if version != GALLERY_VERSION {
            bail!("{source}: gallery format version {version} is not supported (this build reads version {GALLERY_VERSION})");
        }
        let len = u64::from_le_bytes(b[12..20].try_into().expect("8 bytes")) as usize;
        let payload = &b[HEADER..];
        if payload.len() != len {
            bail!("{source}: gallery file is truncated or padded (payload {} bytes, header says {len})", payload.len());
        }
        if Sha256::digest(payload).as_slice() != &b[20..52] {
            bail!("{source}: gallery file is corrupt (checksum mismatch)");
        }
        let g: Gallery = serde_json::from_slice(payload)
            .with_context(|| format!("{source}: gallery payload is not valid"))?;
        for (name, v) in &g.people {
            if let Some(e) = v.iter().find(|e| e.len() != g.dim) {
                bail!(
                    "{source}: field `people.{name}`: embedding has {} values, gallery dim is {}",
                    e.len(),
                    g.dim
                );
            }
        }
        Ok(g)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let b = std::fs::read(path)
            .with_context(|| format!("{}: cannot read gallery", path.display()))?;
        Self::from_bytes(&b, &path.display().to_string())
    }

    /// Writes atomically (temporary file + rename) with mode 0600.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes()?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
        let mut tmp = tempfile::Builder::new()
            .prefix(".gallery")
            .tempfile_in(dir)
            .with_context(|| format!("create a temporary file in {}", dir.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o600))?;
        }
        tmp.write_all(&bytes)?;
        tmp.as_file().sync_all()?;
        tmp.persist(path)
            .with_context(|| format!("write gallery {}", path.display()))?;
        Ok(())
    }
}

/// One point of the ROC of the unknown threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RocPoint {
    pub threshold: f32,
    /// Fraction of genuine scores (a known person against their own samples) at or above.
    pub tpr: f64,
    /// Fraction of impostor scores (best match among other people) at or above.
    pub fpr: f64,
}

/// Scores for choosing the threshold and the chosen operating point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThresholdReport {
    pub genuine: Vec<f32>,
    pub impostor: Vec<f32>,
    pub roc: Vec<RocPoint>,
    /// Maximises TPR - FPR (Youden's J); among equals, the one farthest from any score.
    pub chosen: f32,
    pub chosen_tpr: f64,
    pub chosen_fpr: f64,
}

/// Chooses the threshold between genuine and impostor similarity scores.
pub fn choose_threshold(genuine: &[f32], impostor: &[f32]) -> Result<ThresholdReport> {
    if genuine.is_empty() || impostor.is_empty() {
        bail!(
            "need both genuine and impostor scores to choose a threshold (have {} and {}): enrol at least two people, one with two or more images, or give labelled test images",
            genuine.len(),
            impostor.len()
        );
    }
    let mut all: Vec<f32> = genuine
        .iter()
        .chain(impostor)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    all.sort_by(f32::total_cmp);
    all.dedup();
    let mut cands = vec![all[0] - 0.01];
    cands.extend(all.windows(2).map(|w| (w[0] + w[1]) / 2.0));
    cands.push(all[all.len() - 1] + 0.01);
    let rate = |v: &[f32], t: f32| v.iter().filter(|&&s| s >= t).count() as f64 / v.len() as f64;
    let gap = |t: f32| {
        all.iter()
            .map(|s| (s - t).abs())
            .fold(f32::INFINITY, f32::min)
    };
    let roc: Vec<RocPoint> = cands
        .iter()
        .map(|&t| RocPoint {
            threshold: t,
            tpr: rate(genuine, t),
            fpr: rate(impostor, t),
        })
        .collect();
    let best = roc
        .iter()
        .max_by(|a, b| {
            (a.tpr - a.fpr)
                .total_cmp(&(b.tpr - b.fpr))
                .then(gap(a.threshold).total_cmp(&gap(b.threshold)))
        })
        .copied()
        .expect("non-empty");
    Ok(ThresholdReport {
        genuine: genuine.to_vec(),
        impostor: impostor.to_vec(),
        roc,
        chosen: best.threshold,
        chosen_tpr: best.tpr,
        chosen_fpr: best.fpr,
    })
}

impl Gallery {
    /// Leave-one-out scores within the gallery: each sample against the rest of its own person
    /// (genuine; people with one sample give none) and against every other person (impostor).
    pub fn leave_one_out_scores(&self) -> (Vec<f32>, Vec<f32>) {
        let (mut gen, mut imp) = (Vec::new(), Vec::new());
        for (name, samples) in &self.people {
            for (i, e) in samples.iter().enumerate() {
                let rest: Vec<Vec<f32>> = samples
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, s)| s.clone())
                    .collect();
                if !rest.is_empty() {
                    gen.push(self.similarity(&rest, e));
                }
                let other = self
                    .people
                    .iter()
                    .filter(|(n, s)| *n != name && !s.is_empty())
                    .map(|(_, s)| self.similarity(s, e))
                    .fold(f32::NEG_INFINITY, f32::max);
                if other.is_finite() {
                    imp.push(other);
                }
            }
        }
        (gen, imp)
    }

    /// Scores of labelled embeddings against the gallery: an enrolled label gives a genuine score
    /// (its own person) and an impostor score (best other person); a label not enrolled gives an
    /// impostor score (best of everyone).
    pub fn labelled_scores(&self, labelled: &[(String, Vec<f32>)]) -> (Vec<f32>, Vec<f32>) {
        let (mut gen, mut imp) = (Vec::new(), Vec::new());
        for (label, e) in labelled {
            let mut best_other = f32::NEG_INFINITY;
            for (name, samples) in &self.people {
                if samples.is_empty() {
                    continue;
                }
                let s = self.similarity(samples, e);
                if name == label {
                    gen.push(s);
                } else {
                    best_other = best_other.max(s);
                }
            }
            if best_other.is_finite() {
                imp.push(best_other);
            }
        }
        (gen, imp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(dim: usize, i: usize, j: usize, a: f32) -> Vec<f32> {
        let mut v = vec![0.0; dim];
        v[i] = a.cos();
        v[j] = a.sin();
        v
    }

    fn sample() -> Gallery {
        let mut g = Gallery::new(EmbedderKind::MobileFaceNet, 4);
        g.add("alice", [unit(4, 0, 1, 0.0), unit(4, 0, 1, 0.2)])
            .unwrap();
        g.add("bob", [unit(4, 2, 3, 0.0)]).unwrap();
        g.threshold = Some(0.5);
        g
    }

    #[test]
    fn classify_names_and_unknowns() {
        let g = sample();
        let m = g.classify(&unit(4, 0, 1, 0.1));
        assert_eq!(m.name, "alice");
        assert!(m.score > 0.99);
        let m = g.classify(&unit(4, 2, 3, 0.3));
        assert_eq!(m.name, "bob");
        // Orthogonal to everyone.
        let m = g.classify(&[0.0, 0.0, 0.0, 0.0]);
        assert_eq!(m.name, UNKNOWN);
        assert_eq!(m.nearest.as_deref().map(|_| ()), Some(()));
        let mut g2 = g.clone();
        g2.classifier = ClassifierKind::Centroid;
        assert_eq!(g2.classify(&unit(4, 0, 1, 0.1)).name, "alice");
        assert_eq!(
            Gallery::new(EmbedderKind::FaceNet, 4)
                .classify(&[1.0, 0.0, 0.0, 0.0])
                .name,
            UNKNOWN
        );
    }

    #[test]
    fn bad_names_and_vectors_refused() {
        let mut g = sample();
        assert!(g.add("unknown", [vec![1.0; 4]]).is_err());
        assert!(g.add(" ", [vec![1.0; 4]]).is_err());
        assert!(g.add("c", [vec![1.0; 3]]).is_err());
        assert!(g.add("c", [vec![f32::NAN, 0.0, 0.0, 0.0]]).is_err());
        assert_eq!(g.forget("bob"), Some(1));
        assert_eq!(g.forget("bob"), None);
    }

    #[test]
    fn round_trip_and_corruption() {
        let g = sample();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/g.gallery");
        g.save(&p).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600);
        }
        assert_eq!(Gallery::load(&p).unwrap(), g);
        // Overwrite keeps it atomic and readable; no temporary files left behind.
        g.save(&p).unwrap();
        assert_eq!(std::fs::read_dir(p.parent().unwrap()).unwrap().count(), 1);

        let bytes = g.to_bytes().unwrap();
        let mut bad = bytes.clone();
        let k = bad.len() - 5;
        bad[k] ^= 0x55;
        let e = Gallery::from_bytes(&bad, "x.gallery")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.gallery") && e.contains("corrupt"), "{e}");
        let e = Gallery::from_bytes(&bytes[..bytes.len() - 3], "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated"), "{e}");
        let e = Gallery::from_bytes(b"\x89PNG\r\n\x1a\n0000000000000", "photo.png")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("photo.png") && e.contains("not an idtrack face gallery"),
            "{e}"
        );
        let mut v2 = bytes.clone();
        v2[8] = 9;
        let e = Gallery::from_bytes(&v2, "x").unwrap_err().to_string();
        assert!(e.contains("version 9"), "{e}");
        assert!(Gallery::load(&dir.path().join("missing")).is_err());
    }

    #[test]
    fn threshold_between_separable_scores() {
        let r = choose_threshold(&[0.7, 0.8, 0.9], &[0.1, 0.2, 0.3]).unwrap();
        assert!(r.chosen > 0.3 && r.chosen < 0.7, "{}", r.chosen);
        assert_eq!((r.chosen_tpr, r.chosen_fpr), (1.0, 0.0));
        assert!((r.chosen - 0.5).abs() < 1e-6);
        // Overlapping: still the best J.
        let r = choose_threshold(&[0.4, 0.8, 0.9], &[0.1, 0.5, 0.2]).unwrap();
        assert!((r.chosen_tpr - r.chosen_fpr - (2.0 / 3.0)).abs() < 1e-9);
        assert!(choose_threshold(&[], &[0.1]).is_err());
        let g = sample();
        let (gen, imp) = g.leave_one_out_scores();
        assert_eq!(gen.len(), 2);
        assert_eq!(imp.len(), 3);
        assert!(gen.iter().all(|&s| s > 0.9) && imp.iter().all(|&s| s < 0.1));
    }
}
