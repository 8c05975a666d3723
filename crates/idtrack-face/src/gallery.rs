//! The gallery of enrolled people and the classifier that names a face or calls it unknown.
//!
//! A gallery stores embeddings only, never images. On disk it is a small versioned container:
//! magic `IDTKGALL`, format version (u32 LE), payload length (u64 LE), SHA-256 of the payload, then
//! the payload as JSON. It is written to a temporary file in the same directory with owner-only
//! permissions and renamed over the old one, so a crash never leaves half a gallery.
//!
//! Changes go through [`Gallery::update`], which holds an advisory lock (`flock`, on a
//! `.<name>.lock` file beside the gallery) from the read to the rename: two enrolments at once
//! both survive, and a `forget` is never undone by an enrolment that read the file before it.
//!
//! Per person the gallery keeps the enrolment time and an optional expiry; expired people are
//! not recognised, and [`Gallery::prune`] removes them. Names follow [`validate_name`].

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
    /// Enrolment time and expiry per person (absent in galleries written before these were kept:
    /// such people have no known enrolment time and never expire).
    #[serde(default)]
    pub records: BTreeMap<String, PersonRecord>,
}

/// What the gallery keeps about a person besides the embeddings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PersonRecord {
    /// When the person was first enrolled, Unix seconds (UTC).
    pub enrolled_at: Option<u64>,
    /// From this time (Unix seconds, UTC) on the person is not recognised and [`Gallery::prune`]
    /// removes them; `None`: never.
    pub expires_at: Option<u64>,
}

/// Longest person name, in characters.
pub const MAX_NAME_CHARS: usize = 64;

/// Checks a person name (after trimming spaces) and returns it trimmed. The rule: 1 to
/// [`MAX_NAME_CHARS`] characters, each a letter or digit (any script) or one of `_ - . '` and
/// space; no `..`; not `unknown`. Names end up in CSV cells, JSON, file names and one-line
/// listings, so separators (`,` `"` `/` `\\`), quotes and control characters are refused.
pub fn validate_name(name: &str) -> Result<&str> {
    let name = name.trim_matches(' ');
    let n = name.chars().count();
    if n == 0 {
        bail!("person name is empty");
    }
    if n > MAX_NAME_CHARS {
        bail!("person name is {n} characters long (at most {MAX_NAME_CHARS})");
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_alphanumeric() || matches!(c, '_' | '-' | '.' | '\'' | ' ')))
    {
        bail!("person name {name:?} contains {c:?}: use letters, digits, `_`, `-`, `.`, `'` and spaces");
    }
    if name.contains("..") {
        bail!("person name {name:?} contains `..`");
    }
    if name == UNKNOWN {
        bail!("person name `{UNKNOWN}` is reserved for faces the gallery does not know");
    }
    Ok(name)
}

/// Now, Unix seconds.
pub fn unix_now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Parses an expiry date `YYYY-MM-DD` as the Unix time of 00:00 UTC that day.
pub fn parse_date(s: &str) -> Result<u64> {
    let bad = || anyhow::anyhow!("date `{s}` is not YYYY-MM-DD");
    let mut it = s.trim().splitn(3, '-');
    let mut part = |len: usize| -> Result<u32> {
        let p = it.next().ok_or_else(bad)?;
        if p.len() != len || !p.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        p.parse().map_err(|_| bad())
    };
    let (y, m, d) = (part(4)?, part(2)?, part(2)?);
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days_in = [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    if y < 1970 || !(1..=12).contains(&m) || d == 0 || d > days_in[m as usize - 1] {
        return Err(bad());
    }
    Ok(days_from_civil(y as i64, m, d) as u64 * 86_400)
}

/// `YYYY-MM-DD` (UTC) of a Unix time, for listings.
pub fn format_date(unix: u64) -> String {
    // Inverse of `days_from_civil` (Hinnant's `civil_from_days`).
    let z = (unix / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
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
            records: BTreeMap::new(),
        }
    }

    pub fn threshold(&self) -> f32 {
        self.threshold
            .unwrap_or_else(|| default_threshold(self.embedder))
    }

    /// Adds embeddings for `name` (normalised here), enrolled now. Names must pass
    /// [`validate_name`]; vectors of the wrong length or with non-finite values are refused. All
    /// or nothing: on an error the gallery is unchanged.
    pub fn add(
        &mut self,
        name: &str,
        embeddings: impl IntoIterator<Item = Vec<f32>>,
    ) -> Result<usize> {
        self.add_at(name, embeddings, unix_now())
    }

    /// [`Gallery::add`] with the enrolment time given (Unix seconds); a person enrolled before
    /// keeps the first enrolment time.
    pub fn add_at(
        &mut self,
        name: &str,
        embeddings: impl IntoIterator<Item = Vec<f32>>,
        now: u64,
    ) -> Result<usize> {
        let name = validate_name(name).context("gallery")?;
        let mut new = Vec::new();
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
            new.push(e);
        }
        let n = new.len();
        if n == 0 {
            return Ok(0);
        }
        self.people.entry(name.to_string()).or_default().extend(new);
        let r = self.records.entry(name.to_string()).or_default();
        r.enrolled_at.get_or_insert(now);
        Ok(n)
    }

    /// Sets or clears when `name` expires (Unix seconds).
    pub fn set_expiry(&mut self, name: &str, expires_at: Option<u64>) -> Result<()> {
        let name = name.trim();
        if !self.people.contains_key(name) {
            bail!("gallery: no person named `{name}`");
        }
        self.records.entry(name.to_string()).or_default().expires_at = expires_at;
        Ok(())
    }

    /// The record of `name` (default for people enrolled before records were kept).
    pub fn record(&self, name: &str) -> PersonRecord {
        self.records.get(name).copied().unwrap_or_default()
    }

    /// Whether `name` has expired at `now` (Unix seconds).
    pub fn is_expired(&self, name: &str, now: u64) -> bool {
        self.record(name).expires_at.is_some_and(|t| t <= now)
    }

    /// Removes everyone expired at `now`; returns their names.
    pub fn prune(&mut self, now: u64) -> Vec<String> {
        let gone: Vec<String> = self
            .people
            .keys()
            .filter(|n| self.is_expired(n, now))
            .cloned()
            .collect();
        for n in &gone {
            self.forget(n);
        }
        gone
    }

    /// Removes a person and their record; returns how many embeddings went with them.
    pub fn forget(&mut self, name: &str) -> Option<usize> {
        let name = name.trim();
        self.records.remove(name);
        self.people.remove(name).map(|v| v.len())
    }

    /// Checks that the gallery's embeddings have the length `embedder` produces: a gallery of
    /// another length (a crafted or mismatched file) would compare vectors of different sizes.
    pub fn check_dim(&self, embedder_dim: usize) -> Result<()> {
        if self.dim != embedder_dim {
            bail!(
                "gallery field `dim` is {} but the {} embedder gives {embedder_dim}-d embeddings",
                self.dim,
                self.embedder.name()
            );
        }
        Ok(())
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

    /// Names a (normalised) embedding; people expired now are left out.
    pub fn classify(&self, e: &[f32]) -> Match {
        self.classify_at(e, unix_now())
    }

    /// [`Gallery::classify`] among the people not expired at `now` (Unix seconds).
    pub fn classify_at(&self, e: &[f32], now: u64) -> Match {
        let mut best: Option<(&str, f32)> = None;
        for (name, samples) in &self.people {
            if samples.is_empty() || self.is_expired(name, now) {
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
            if let Err(e) = validate_name(name) {
                bail!("{source}: field `people`: {e:#} (not a gallery written by `idtrack face enroll`)");
            }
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

    /// Reads the gallery at `path` (or starts from `new` when there is none; `None`: a missing
    /// file is an error), applies `f` and writes the result, all under an exclusive advisory lock
    /// on `.<file name>.lock` beside it, so concurrent updates are applied one after the other and
    /// none is lost. When `f` fails nothing is written. Readers need no lock: [`Gallery::save`]
    /// replaces the file by a rename, so a reader sees the old or the new gallery.
    pub fn update<T>(
        path: &Path,
        new: Option<Gallery>,
        f: impl FnOnce(&mut Gallery) -> Result<T>,
    ) -> Result<T> {
        let _lock = lock(path)?;
        let mut g = match (path.exists(), new) {
            (true, _) => Gallery::load(path)?,
            (false, Some(g)) => g,
            (false, None) => bail!("{}: no gallery at this path", path.display()),
        };
        let out = f(&mut g)?;
        g.save(path)?;
        Ok(out)
    }

    /// Writes atomically (temporary file + rename) with mode 0600. Use [`Gallery::update`] for a
    /// read-modify-write: `save` alone does not stop a concurrent writer's changes being lost.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes()?;
        let dir = dir_of(path);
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

/// Directory of a gallery path (`.` for a bare file name).
fn dir_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Takes the exclusive lock of the gallery at `path` (blocking until it is free); released when
/// the returned file is dropped. The lock file is created 0600 and left in place: removing it
/// would let two writers lock different files.
fn lock(path: &Path) -> Result<std::fs::File> {
    let dir = dir_of(path);
    std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file path", path.display()))?;
    let lock_path = dir.join(format!(".{}.lock", name.to_string_lossy()));
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.mode(0o600);
    }
    let file = opts
        .open(&lock_path)
        .with_context(|| format!("{}: cannot open the gallery lock", lock_path.display()))?;
    file.lock()
        .with_context(|| format!("{}: cannot lock", lock_path.display()))?;
    Ok(file)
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
        g.add_at("alice", [unit(4, 0, 1, 0.0), unit(4, 0, 1, 0.2)], 1000)
            .unwrap();
        g.add_at("bob", [unit(4, 2, 3, 0.0)], 1000).unwrap();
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
        // One bad vector among good ones adds none of them.
        assert!(g.add("c", [vec![1.0; 4], vec![1.0; 3]]).is_err());
        assert!(!g.people.contains_key("c"));
        assert_eq!(g.forget("bob"), Some(1));
        assert_eq!(g.forget("bob"), None);
    }

    #[test]
    fn names_follow_the_documented_rule() {
        let long = "a".repeat(MAX_NAME_CHARS + 1);
        let max = "é".repeat(MAX_NAME_CHARS);
        for bad in [
            "a,b",
            "a\"b",
            "a\nb",
            "x\r",
            "tab\there",
            "../x",
            "a/b",
            "a\\b",
            "..",
            "a..b",
            "",
            "   ",
            "unknown",
            "nul\0",
            "semi;colon",
            "back`tick",
            long.as_str(),
        ] {
            assert!(validate_name(bad).is_err(), "{bad:?} accepted");
            let mut g = sample();
            let e = g.add(bad, [vec![1.0; 4]]).unwrap_err();
            assert!(format!("{e:#}").contains("name"), "{e:#}");
            assert_eq!(g, sample(), "{bad:?} changed the gallery");
        }
        for good in [
            "kit",
            "Barack Obama",
            "O'Neil",
            "Jean-Luc_2.0",
            "Zoë",
            "李小龙",
            &max,
        ] {
            assert_eq!(validate_name(good).unwrap(), good, "{good:?} refused");
        }
        assert_eq!(validate_name("  kit ").unwrap(), "kit");
        // A crafted file with such a name does not load.
        let mut g = sample();
        g.people
            .insert("evil\nbob: 9 embeddings".into(), vec![vec![1.0; 4]]);
        let e = Gallery::from_bytes(&g.to_bytes().unwrap(), "crafted.gallery").unwrap_err();
        assert!(format!("{e:#}").contains("crafted.gallery"), "{e:#}");
    }

    #[test]
    fn dim_is_checked_against_the_embedder() {
        let g = sample();
        let e = g.check_dim(192).unwrap_err().to_string();
        assert!(
            e.contains("`dim`") && e.contains("4") && e.contains("192"),
            "{e}"
        );
        assert!(g.check_dim(4).is_ok());
    }

    #[test]
    fn enrolment_time_expiry_and_prune() {
        let day = 86_400;
        let t0 = parse_date("2026-12-22").unwrap();
        assert_eq!(format_date(t0), "2026-12-22");
        assert_eq!(parse_date("1970-01-01").unwrap(), 0);
        assert_eq!(
            parse_date("2000-03-01").unwrap() - parse_date("2000-02-28").unwrap(),
            2 * day
        );
        for bad in [
            "2026-13-01",
            "2026-02-30",
            "2025-02-29",
            "26-01-01",
            "2026/01/01",
            "x",
            "",
        ] {
            assert!(parse_date(bad).is_err(), "{bad}");
        }
        let mut g = Gallery::new(EmbedderKind::MobileFaceNet, 4);
        g.add_at("alice", [unit(4, 0, 1, 0.0)], t0).unwrap();
        g.add_at("bob", [unit(4, 2, 3, 0.0)], t0).unwrap();
        g.add_at("alice", [unit(4, 0, 1, 0.1)], t0 + day).unwrap();
        assert_eq!(
            g.record("alice").enrolled_at,
            Some(t0),
            "first enrolment kept"
        );
        g.set_expiry("bob", Some(t0 + 10 * day)).unwrap();
        assert!(g.set_expiry("carol", None).is_err());
        let bob = unit(4, 2, 3, 0.05);
        assert_eq!(g.classify_at(&bob, t0 + 9 * day).name, "bob");
        // From the expiry on, bob is not recognised, then pruned.
        let m = g.classify_at(&bob, t0 + 10 * day);
        assert_eq!(
            (m.name.as_str(), m.nearest.as_deref()),
            (UNKNOWN, Some("alice"))
        );
        assert!(g.prune(t0 + 9 * day).is_empty());
        assert_eq!(g.prune(t0 + 10 * day), vec!["bob".to_string()]);
        assert!(!g.people.contains_key("bob") && !g.records.contains_key("bob"));
        // Records survive the file; a gallery written without them still loads.
        let back = Gallery::from_bytes(&g.to_bytes().unwrap(), "g").unwrap();
        assert_eq!(back, g);
        let mut old: serde_json::Value = serde_json::to_value(&g).unwrap();
        old.as_object_mut().unwrap().remove("records");
        let payload = serde_json::to_vec(&old).unwrap();
        let mut bytes = g.to_bytes().unwrap()[..HEADER].to_vec();
        bytes[12..20].copy_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes[20..52].copy_from_slice(&Sha256::digest(&payload));
        bytes.extend_from_slice(&payload);
        let old = Gallery::from_bytes(&bytes, "old.gallery").unwrap();
        assert_eq!(old.people, g.people);
        assert_eq!(old.record("alice"), PersonRecord::default());
        assert!(!old.is_expired("alice", u64::MAX));
    }

    /// Concurrent enrolments and a forget, each a read-modify-write that takes a while: with the
    /// lock every change survives (without it, most enrolments were lost).
    #[test]
    fn concurrent_updates_all_survive() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.gallery");
        let mut g0 = Gallery::new(EmbedderKind::MobileFaceNet, 4);
        g0.add("biden", [unit(4, 0, 1, 0.0)]).unwrap();
        g0.save(&p).unwrap();
        let slow = std::time::Duration::from_millis(30);
        let mut threads = Vec::new();
        for i in 0..6 {
            let p = p.clone();
            threads.push(std::thread::spawn(move || {
                let new = Gallery::new(EmbedderKind::MobileFaceNet, 4);
                Gallery::update(&p, Some(new), |g| {
                    std::thread::sleep(slow);
                    g.add(&format!("person{i}"), [unit(4, 2, 3, i as f32 * 0.1)])
                })
                .unwrap();
            }));
        }
        let q = p.clone();
        threads.push(std::thread::spawn(move || {
            Gallery::update(&q, None, |g| {
                std::thread::sleep(slow);
                g.forget("biden").context("biden enrolled")
            })
            .unwrap();
        }));
        for t in threads {
            t.join().unwrap();
        }
        let g = Gallery::load(&p).unwrap();
        let names: Vec<&str> = g.people.keys().map(String::as_str).collect();
        assert_eq!(
            names,
            ["person0", "person1", "person2", "person3", "person4", "person5"]
        );
        // A failed update writes nothing; a missing gallery without `new` is an error.
        let before = std::fs::read(&p).unwrap();
        assert!(Gallery::update(&p, None, |g| g.add("a,b", [vec![1.0; 4]])).is_err());
        assert_eq!(std::fs::read(&p).unwrap(), before);
        let e = Gallery::update(&dir.path().join("none.gallery"), None, |_| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.gallery"), "{e}");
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
