//! Leg classifier: a random forest of CART trees, trained here in Rust.
//!
//! Why a random forest rather than Arras' AdaBoost stumps: it is what leg_tracker and SPENCER ship
//! (SPENCER reports F1 0.908 with it on LMS500 data), it needs no feature scaling, it is robust to
//! the correlated features of [`crate::features`], and the fraction of trees voting "leg" is a usable
//! confidence that the tracker thresholds and averages. Splits are found on per-feature quantile
//! histograms (64 bins), which makes training on ~10^5 segments take seconds.

use crate::features::{LegFeatures, FEATURE_NAMES, NUM_FEATURES};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Anything that turns segment features into a leg probability.
pub trait LegClassifier: Send + Sync {
    /// Probability in [0, 1] that the segment is a human leg.
    fn probability(&self, f: &LegFeatures) -> f64;
}

/// Training parameters. Defaults follow leg_tracker's OpenCV forest where it makes sense (fully
/// grown trees from min 2 samples, ~sqrt(features) candidates per split) with fewer, depth-limited
/// trees so the committed model stays small.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ForestParams {
    pub n_trees: usize,
    pub max_depth: usize,
    pub min_samples_leaf: usize,
    /// Candidate features per split; 0 means `round(sqrt(NUM_FEATURES))`.
    pub max_features: usize,
    /// Histogram bins per feature.
    pub bins: usize,
    /// Reweight classes so both carry the same total weight (negatives outnumber legs ~10:1).
    pub balance_classes: bool,
    pub seed: u64,
}

impl Default for ForestParams {
    fn default() -> Self {
        ForestParams {
            n_trees: 40,
            max_depth: 14,
            min_samples_leaf: 3,
            max_features: 0,
            bins: 64,
            balance_classes: true,
            seed: 1,
        }
    }
}

/// One tree as flat arrays; node `i` is a leaf when `feature[i] == LEAF`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Tree {
    #[serde(rename = "f")]
    feature: Vec<u8>,
    #[serde(rename = "t")]
    threshold: Vec<f32>,
    #[serde(rename = "l")]
    left: Vec<u32>,
    #[serde(rename = "r")]
    right: Vec<u32>,
    /// Leaf probability of "leg" (unused for inner nodes).
    #[serde(rename = "v")]
    value: Vec<f32>,
}

const LEAF: u8 = u8::MAX;

impl Tree {
    fn predict(&self, x: &[f64; NUM_FEATURES]) -> f32 {
        let mut i = 0usize;
        loop {
            let f = self.feature[i];
            if f == LEAF {
                return self.value[i];
            }
            i = if x[f as usize] <= self.threshold[i] as f64 {
                self.left[i]
            } else {
                self.right[i]
            } as usize;
        }
    }
    fn check(&self, source: &str, t: usize, n_features: usize) -> Result<(), ModelError> {
        let n = self.feature.len();
        let bad = |m: String| ModelError::Invalid {
            path: source.into(),
            field: format!("trees[{t}]"),
            message: m,
        };
        if n == 0 {
            return Err(bad("empty tree".into()));
        }
        for (name, len) in [
            ("t", self.threshold.len()),
            ("l", self.left.len()),
            ("r", self.right.len()),
            ("v", self.value.len()),
        ] {
            if len != n {
                return Err(bad(format!(
                    "array `{name}` has {len} entries, `f` has {n}"
                )));
            }
        }
        for i in 0..n {
            let f = self.feature[i];
            if f == LEAF {
                if !(0.0..=1.0).contains(&self.value[i]) {
                    return Err(bad(format!(
                        "leaf {i} value {} not in [0, 1]",
                        self.value[i]
                    )));
                }
                continue;
            }
            if f as usize >= n_features {
                return Err(bad(format!("node {i} uses feature {f}")));
            }
            // Children must point forward so prediction always terminates.
            for c in [self.left[i], self.right[i]] {
                if c as usize <= i || c as usize >= n {
                    return Err(bad(format!("node {i} has child {c} out of order")));
                }
            }
        }
        Ok(())
    }
}

/// How a model was produced and how well it did on held-out data, stored in the model file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelMeta {
    /// The command line that produced the model.
    pub command: String,
    pub train_positives: usize,
    pub train_negatives: usize,
    pub test_positives: usize,
    pub test_negatives: usize,
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    pub balanced_f1: f64,
    /// How the held-out split was made.
    pub split: String,
    pub params: Option<ForestParams>,
    /// Segmentation used for training (the tracker should use the same).
    pub jump_distance: f64,
    pub min_points: usize,
}

/// A trained random forest over [`LegFeatures`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomForest {
    format: String,
    feature_names: Vec<String>,
    pub meta: ModelMeta,
    trees: Vec<Tree>,
}

/// A model file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a leg model: {source}")]
    Parse {
        path: String,
        source: serde_json::Error,
    },
    #[error("{path}: field `{field}`: {message}")]
    Invalid {
        path: String,
        field: String,
        message: String,
    },
}

const FORMAT: &str = "idtrack-leg-forest-v1";

/// The model trained by `idtrack legs train` on the leg_tracker bags, committed with the crate so
/// that the default works from any working directory (see docs/tracker.md for the command).
const DEFAULT_MODEL: &str = include_str!("../models/legs_forest.json");

impl RandomForest {
    /// The committed default model.
    pub fn default_model() -> RandomForest {
        // The file is checked by a unit test; failing here would be a build defect, not bad input.
        Self::from_json(DEFAULT_MODEL, "<built-in legs_forest.json>")
            .expect("built-in leg model is valid")
    }

    pub fn from_json(text: &str, source: &str) -> Result<RandomForest, ModelError> {
        let m: RandomForest = serde_json::from_str(text).map_err(|e| ModelError::Parse {
            path: source.into(),
            source: e,
        })?;
        if m.format != FORMAT {
            return Err(ModelError::Invalid {
                path: source.into(),
                field: "format".into(),
                message: format!("expected `{FORMAT}`, found `{}`", m.format),
            });
        }
        let mut m = m;
        let map = feature_map(&m.feature_names, source)?;
        if m.trees.is_empty() {
            return Err(ModelError::Invalid {
                path: source.into(),
                field: "trees".into(),
                message: "no trees".into(),
            });
        }
        for (i, t) in m.trees.iter_mut().enumerate() {
            t.check(source, i, map.len())?;
            for f in t.feature.iter_mut().filter(|f| **f != LEAF) {
                *f = map[*f as usize];
            }
        }
        m.feature_names = FEATURE_NAMES.iter().map(|s| s.to_string()).collect();
        Ok(m)
    }

    pub fn load(path: &Path) -> Result<RandomForest, ModelError> {
        let s = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_json(&s, &path.display().to_string())
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("forest serialises")
    }

    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        std::fs::write(path, self.to_json()).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            source: e,
        })
    }

    pub fn n_trees(&self) -> usize {
        self.trees.len()
    }
    pub fn n_nodes(&self) -> usize {
        self.trees.iter().map(|t| t.feature.len()).sum()
    }

    /// Trains a forest. `y[i]` is true for legs. Panics never; an empty or one-class set gives a
    /// forest that always answers the prior.
    pub fn train(x: &[LegFeatures], y: &[bool], params: &ForestParams) -> RandomForest {
        Self::train_weighted(x, y, &[], params)
    }

    /// As [`RandomForest::train`] with a weight per sample (empty: all 1), for example to count
    /// simulated samples less than real ones. Class balancing applies on top, by total weight.
    pub fn train_weighted(
        x: &[LegFeatures],
        y: &[bool],
        sample_weight: &[f64],
        params: &ForestParams,
    ) -> RandomForest {
        let n = x.len().min(y.len());
        let sw = |i: usize| sample_weight.get(i).copied().unwrap_or(1.0).max(0.0);
        let (edges, binned) = bin_features(&x[..n], params.bins.clamp(2, 255));
        let npos: f64 = (0..n).filter(|&i| y[i]).map(sw).sum();
        let nneg: f64 = (0..n).filter(|&i| !y[i]).map(sw).sum();
        let (wp, wn) = if params.balance_classes && npos > 0.0 && nneg > 0.0 {
            let tot = npos + nneg;
            (tot / (2.0 * npos), tot / (2.0 * nneg))
        } else {
            (1.0, 1.0)
        };
        let mtry = if params.max_features == 0 {
            ((NUM_FEATURES as f64).sqrt().round() as usize).max(1)
        } else {
            params.max_features.min(NUM_FEATURES)
        };
        let mut rng = SplitMix(params.seed);
        let mut trees = Vec::with_capacity(params.n_trees);
        for _ in 0..params.n_trees.max(1) {
            // Bootstrap sample as per-sample multiplicities.
            let mut count = vec![0u32; n];
            for _ in 0..n {
                count[rng.below(n.max(1))] += 1;
            }
            let idx: Vec<u32> = (0..n as u32).filter(|&i| count[i as usize] > 0).collect();
            let w: Vec<f64> = (0..n)
                .map(|i| count[i] as f64 * sw(i) * if y[i] { wp } else { wn })
                .collect();
            let mut b = TreeBuilder {
                binned: &binned,
                edges: &edges,
                y,
                w: &w,
                params,
                mtry,
                nbins: edges.iter().map(|e| e.len() + 1).collect(),
                tree: Tree {
                    feature: vec![],
                    threshold: vec![],
                    left: vec![],
                    right: vec![],
                    value: vec![],
                },
            };
            b.build(idx, 0, &mut rng);
            trees.push(b.tree);
        }
        RandomForest {
            format: FORMAT.into(),
            feature_names: FEATURE_NAMES.iter().map(|s| s.to_string()).collect(),
            meta: ModelMeta {
                params: Some(*params),
                ..Default::default()
            },
            trees,
        }
    }
}

impl LegClassifier for RandomForest {
    fn probability(&self, f: &LegFeatures) -> f64 {
        let s: f32 = self.trees.iter().map(|t| t.predict(&f.0)).sum();
        (s / self.trees.len().max(1) as f32) as f64
    }
}

/// Per-feature quantile edges and every sample's bin per feature (what split search works on).
pub(crate) type Binned = (Vec<Vec<f64>>, Vec<[u8; NUM_FEATURES]>);

pub(crate) fn bin_features(x: &[LegFeatures], nbins: usize) -> Binned {
    let edges: Vec<Vec<f64>> = (0..NUM_FEATURES)
        .map(|f| quantile_edges(x.iter().map(|v| v.0[f]), nbins))
        .collect();
    let binned = x
        .iter()
        .map(|v| {
            let mut b = [0u8; NUM_FEATURES];
            for f in 0..NUM_FEATURES {
                b[f] = bin_of(&edges[f], v.0[f]);
            }
            b
        })
        .collect();
    (edges, binned)
}

/// Where each feature a model file names is in today's [`FEATURE_NAMES`], so that a model trained
/// on an earlier (smaller) feature set keeps working after features are added. A name that no
/// longer exists is an error naming the file.
pub(crate) fn feature_map(names: &[String], source: &str) -> Result<Vec<u8>, ModelError> {
    names
        .iter()
        .map(|n| {
            FEATURE_NAMES
                .iter()
                .position(|k| k == n)
                .map(|i| i as u8)
                .ok_or_else(|| ModelError::Invalid {
                    path: source.into(),
                    field: "feature_names".into(),
                    message: format!("unknown feature `{n}` (known: {FEATURE_NAMES:?})"),
                })
        })
        .collect()
}

/// A leg model file of either kind (random forest or AdaBoost), told apart by its `format` field.
pub fn load_classifier(path: &Path) -> Result<std::sync::Arc<dyn LegClassifier>, ModelError> {
    let s = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let src = path.display().to_string();
    #[derive(Deserialize)]
    struct Head {
        format: String,
    }
    let head: Head = serde_json::from_str(&s).map_err(|e| ModelError::Parse {
        path: src.clone(),
        source: e,
    })?;
    Ok(match head.format.as_str() {
        crate::boost::FORMAT => {
            std::sync::Arc::new(crate::boost::BoostedStumps::from_json(&s, &src)?)
        }
        _ => std::sync::Arc::new(RandomForest::from_json(&s, &src)?),
    })
}

/// Up to `nbins - 1` distinct quantile edges of the finite values.
fn quantile_edges(vals: impl Iterator<Item = f64>, nbins: usize) -> Vec<f64> {
    let mut v: Vec<f64> = vals.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return vec![];
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let mut e: Vec<f64> = (1..nbins).map(|k| v[(k * (v.len() - 1)) / nbins]).collect();
    e.dedup();
    // The last edge must leave something on the right.
    if e.last() == v.last() {
        e.pop();
    }
    e
}

/// Bin `b` holds values `edges[b-1] < v <= edges[b]`.
fn bin_of(edges: &[f64], v: f64) -> u8 {
    edges.partition_point(|&e| e < v) as u8
}

struct TreeBuilder<'a> {
    binned: &'a [[u8; NUM_FEATURES]],
    edges: &'a [Vec<f64>],
    y: &'a [bool],
    w: &'a [f64],
    params: &'a ForestParams,
    mtry: usize,
    nbins: Vec<usize>,
    tree: Tree,
}

impl TreeBuilder<'_> {
    fn push_leaf(&mut self, p: f64) -> u32 {
        let t = &mut self.tree;
        t.feature.push(LEAF);
        t.threshold.push(0.0);
        t.left.push(0);
        t.right.push(0);
        t.value.push(p.clamp(0.0, 1.0) as f32);
        (t.feature.len() - 1) as u32
    }

    fn build(&mut self, idx: Vec<u32>, depth: usize, rng: &mut SplitMix) -> u32 {
        let (mut wpos, mut wtot) = (0.0, 0.0);
        for &i in &idx {
            let w = self.w[i as usize];
            wtot += w;
            if self.y[i as usize] {
                wpos += w;
            }
        }
        let p = if wtot > 0.0 { wpos / wtot } else { 0.0 };
        if depth >= self.params.max_depth
            || idx.len() < 2 * self.params.min_samples_leaf.max(1)
            || p <= 0.0
            || p >= 1.0
        {
            return self.push_leaf(p);
        }
        let parent_gini = 1.0 - p * p - (1.0 - p) * (1.0 - p);
        // Choose mtry distinct features (partial Fisher-Yates).
        let mut feats: [usize; NUM_FEATURES] = std::array::from_fn(|i| i);
        let mut best: Option<(f64, usize, usize)> = None; // (gain, feature, bin)
        let mut hist = vec![[0.0f64; 2]; 256];
        let mut cnt = vec![0u32; 256];
        for k in 0..self.mtry {
            let j = k + rng.below(NUM_FEATURES - k);
            feats.swap(k, j);
            let f = feats[k];
            let nb = self.nbins[f];
            if nb < 2 {
                continue;
            }
            for h in hist.iter_mut().take(nb) {
                *h = [0.0, 0.0];
            }
            for c in cnt.iter_mut().take(nb) {
                *c = 0;
            }
            for &i in &idx {
                let b = self.binned[i as usize][f] as usize;
                hist[b][self.y[i as usize] as usize] += self.w[i as usize];
                cnt[b] += 1;
            }
            let (mut lneg, mut lpos, mut lcnt) = (0.0, 0.0, 0usize);
            for b in 0..nb - 1 {
                lneg += hist[b][0];
                lpos += hist[b][1];
                lcnt += cnt[b] as usize;
                let rcnt = idx.len() - lcnt;
                if lcnt < self.params.min_samples_leaf || rcnt < self.params.min_samples_leaf {
                    continue;
                }
                let lw = lneg + lpos;
                let rw = wtot - lw;
                if lw <= 0.0 || rw <= 0.0 {
                    continue;
                }
                let rpos = wpos - lpos;
                let gl = 1.0 - (lpos / lw).powi(2) - (lneg / lw).powi(2);
                let gr = 1.0 - (rpos / rw).powi(2) - ((rw - rpos) / rw).powi(2);
                let gain = parent_gini - (lw * gl + rw * gr) / wtot;
                if gain > 1e-12 && best.is_none_or(|(g, _, _)| gain > g) {
                    best = Some((gain, f, b));
                }
            }
        }
        let Some((_, f, b)) = best else {
            return self.push_leaf(p);
        };
        let node = self.push_leaf(p) as usize;
        let (l, r): (Vec<u32>, Vec<u32>) = idx
            .into_iter()
            .partition(|&i| (self.binned[i as usize][f] as usize) <= b);
        let li = self.build(l, depth + 1, rng);
        let ri = self.build(r, depth + 1, rng);
        let t = &mut self.tree;
        t.feature[node] = f as u8;
        t.threshold[node] = self.edges[f][b] as f32;
        t.left[node] = li;
        t.right[node] = ri;
        node as u32
    }
}

/// Small deterministic PRNG (SplitMix64), so training is reproducible without a rand dependency.
pub(crate) struct SplitMix(pub u64);
impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A standard normal sample (Box-Muller).
    pub fn gauss(&mut self) -> f64 {
        let u1 = ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let u2 = ((self.next_u64() >> 11) as f64) / (1u64 << 53) as f64;
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
}

/// Precision, recall and F1 of thresholded predictions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BinaryScores {
    pub tp: usize,
    pub fp: usize,
    pub tn: usize,
    pub fn_: usize,
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    /// Precision and F1 with the negatives reweighted to as many as the positives (a balanced test
    /// set): comparable across data sets whose clutter-to-leg ratios differ.
    pub balanced_precision: f64,
    pub balanced_f1: f64,
}

impl BinaryScores {
    pub fn compute(
        clf: &dyn LegClassifier,
        x: &[LegFeatures],
        y: &[bool],
        threshold: f64,
    ) -> BinaryScores {
        let p: Vec<f64> = x.iter().map(|f| clf.probability(f)).collect();
        Self::from_probabilities(&p, y, threshold)
    }

    /// The same from leg probabilities already computed (for example pooled over
    /// cross-validation folds).
    pub fn from_probabilities(prob: &[f64], y: &[bool], threshold: f64) -> BinaryScores {
        let mut s = BinaryScores::default();
        for (pr, &l) in prob.iter().zip(y) {
            let p = *pr >= threshold;
            match (p, l) {
                (true, true) => s.tp += 1,
                (true, false) => s.fp += 1,
                (false, false) => s.tn += 1,
                (false, true) => s.fn_ += 1,
            }
        }
        s.precision = s.tp as f64 / (s.tp + s.fp).max(1) as f64;
        s.recall = s.tp as f64 / (s.tp + s.fn_).max(1) as f64;
        let f1 = |p: f64, r: f64| {
            if p + r > 0.0 {
                2.0 * p * r / (p + r)
            } else {
                0.0
            }
        };
        s.f1 = f1(s.precision, s.recall);
        let pos = (s.tp + s.fn_) as f64;
        let neg = (s.fp + s.tn) as f64;
        let fpb = if neg > 0.0 {
            s.fp as f64 * pos / neg
        } else {
            0.0
        };
        s.balanced_precision = if s.tp as f64 + fpb > 0.0 {
            s.tp as f64 / (s.tp as f64 + fpb)
        } else {
            0.0
        };
        s.balanced_f1 = f1(s.balanced_precision, s.recall);
        s
    }
}
