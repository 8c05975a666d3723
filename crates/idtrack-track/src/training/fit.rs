//! Fitting the leg classifier on labelled samples: a random forest or AdaBoost, optionally a
//! second fit with hard negatives weighted up, cross-validation over the time blocks, and
//! precision/recall over a range of thresholds.

use super::samples::Sample;
use crate::boost::{BoostParams, BoostedStumps};
use crate::features::LegFeatures;
use crate::forest::{
    BinaryScores, ForestParams, LegClassifier, ModelError, ModelMeta, RandomForest,
};
use std::path::Path;

/// Which classifier to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClassifierKind {
    /// Random forest, as SPENCER and leg_tracker.
    Forest,
    /// Boosted decision stumps, as Arras et al. 2007.
    AdaBoost,
}

/// A trained leg model of either kind.
#[derive(Debug, Clone)]
pub enum Model {
    Forest(RandomForest),
    Boost(BoostedStumps),
}

impl Model {
    pub fn classifier(&self) -> &dyn LegClassifier {
        match self {
            Model::Forest(f) => f,
            Model::Boost(b) => b,
        }
    }

    /// Stores `meta` (AdaBoost keeps no forest parameters) and writes the model as JSON.
    pub fn save_with_meta(&mut self, meta: ModelMeta, path: &Path) -> Result<(), ModelError> {
        match self {
            Model::Forest(f) => {
                f.meta = meta;
                f.save(path)
            }
            Model::Boost(b) => {
                b.meta = meta;
                b.meta.params = None;
                b.save(path)
            }
        }
    }
}

/// How to fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitConfig {
    pub kind: ClassifierKind,
    pub forest: ForestParams,
    pub boost: BoostParams,
    /// Hard-negative mining: after a first fit, training negatives the model calls legs
    /// (p >= `threshold`) get this much more weight and the model is fitted again (1: off).
    pub hard_negative_weight: f64,
    pub threshold: f64,
}

/// What one fit did, in order (for the caller to report).
#[derive(Debug, Clone, PartialEq)]
pub enum FitStep {
    Forest {
        trees: usize,
        nodes: usize,
        seconds: f64,
    },
    Boost {
        stumps: usize,
        seconds: f64,
    },
    HardNegatives {
        reweighted: usize,
        weight: f64,
    },
}

/// Features, labels and weights of samples; simulated samples weigh `sim_weight`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Design {
    pub x: Vec<LegFeatures>,
    pub y: Vec<bool>,
    pub w: Vec<f64>,
}

impl Design {
    pub fn of(samples: &[&Sample], sim_weight: f64) -> Self {
        Design {
            x: samples.iter().map(|s| s.f).collect(),
            y: samples.iter().map(|s| s.y).collect(),
            w: samples
                .iter()
                .map(|s| if s.source == 1 { sim_weight } else { 1.0 })
                .collect(),
        }
    }

    pub fn positives(&self) -> usize {
        self.y.iter().filter(|&&y| y).count()
    }
}

/// Fits the configured classifier (twice with hard-negative mining). `w` may be shorter than `x`
/// (missing weights are 1).
pub fn fit(cfg: &FitConfig, x: &[LegFeatures], y: &[bool], w: &[f64]) -> (Model, Vec<FitStep>) {
    let mut steps = Vec::new();
    let first = fit_once(cfg, x, y, w, &mut steps);
    if cfg.hard_negative_weight == 1.0 {
        return (first, steps);
    }
    let clf = first.classifier();
    let mut hard = 0;
    let w2: Vec<f64> = (0..x.len())
        .map(|i| {
            let wi = w.get(i).copied().unwrap_or(1.0);
            if !y[i] && clf.probability(&x[i]) >= cfg.threshold {
                hard += 1;
                wi * cfg.hard_negative_weight
            } else {
                wi
            }
        })
        .collect();
    steps.push(FitStep::HardNegatives {
        reweighted: hard,
        weight: cfg.hard_negative_weight,
    });
    let second = fit_once(cfg, x, y, &w2, &mut steps);
    (second, steps)
}

fn fit_once(
    cfg: &FitConfig,
    x: &[LegFeatures],
    y: &[bool],
    w: &[f64],
    steps: &mut Vec<FitStep>,
) -> Model {
    let t = std::time::Instant::now();
    match cfg.kind {
        ClassifierKind::Forest => {
            let f = RandomForest::train_weighted(x, y, w, &cfg.forest);
            steps.push(FitStep::Forest {
                trees: f.n_trees(),
                nodes: f.n_nodes(),
                seconds: t.elapsed().as_secs_f64(),
            });
            Model::Forest(f)
        }
        ClassifierKind::AdaBoost => {
            let b = BoostedStumps::train(x, y, w, &cfg.boost);
            steps.push(FitStep::Boost {
                stumps: b.n_stumps(),
                seconds: t.elapsed().as_secs_f64(),
            });
            Model::Boost(b)
        }
    }
}

/// Cross-validation scores: one per fold, and every held-out probability pooled.
#[derive(Debug, Clone, PartialEq)]
pub struct CvReport {
    pub folds: Vec<BinaryScores>,
    pub probabilities: Vec<f64>,
    pub labels: Vec<bool>,
}

/// Cross-validation over `k` folds of time blocks: fold j holds out every block with
/// `block % k == j` (at the native resolution). `train_only`: samples marked `test` are left out
/// entirely and the fold of the test blocks (`k - 1`) is skipped. Samples of block `u64::MAX`
/// are training data in every fold.
pub fn cross_validate(
    samples: &[Sample],
    cfg: &FitConfig,
    k: u64,
    train_only: bool,
    sim_weight: f64,
) -> CvReport {
    let mut report = CvReport {
        folds: Vec::new(),
        probabilities: Vec::new(),
        labels: Vec::new(),
    };
    let folds = if train_only { k - 1 } else { k };
    let usable = |s: &Sample| !(train_only && s.test);
    for fold in 0..folds {
        let held = |s: &Sample| s.block != u64::MAX && s.block % k == fold;
        let tr: Vec<&Sample> = samples.iter().filter(|s| usable(s) && !held(s)).collect();
        let te: Vec<&Sample> = samples
            .iter()
            .filter(|s| usable(s) && held(s) && s.native)
            .collect();
        let tr = Design::of(&tr, sim_weight);
        let (m, _) = fit(cfg, &tr.x, &tr.y, &tr.w);
        let clf = m.classifier();
        let te = Design::of(&te, sim_weight);
        report
            .folds
            .push(BinaryScores::compute(clf, &te.x, &te.y, cfg.threshold));
        report
            .probabilities
            .extend(te.x.iter().map(|f| clf.probability(f)));
        report.labels.extend(te.y);
    }
    report
}

/// Precision and recall at one threshold, and the same with the negatives reweighted to as many
/// as the positives (a balanced test set, the usual way detector papers report F1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepRow {
    pub threshold: f64,
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    pub balanced_precision: f64,
    pub balanced_f1: f64,
    pub false_positive_rate: f64,
}

/// [`SweepRow`]s at thresholds 0.3 to 0.8 in steps of 0.1, from leg probabilities `p` and labels.
pub fn threshold_sweep(p: &[f64], y: &[bool]) -> Vec<SweepRow> {
    let npos = y.iter().filter(|&&l| l).count().max(1) as f64;
    let nneg = (y.len() as f64 - npos).max(1.0);
    [0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
        .into_iter()
        .map(|th| {
            let tp = p.iter().zip(y).filter(|(p, &l)| l && **p >= th).count() as f64;
            let fp = p.iter().zip(y).filter(|(p, &l)| !l && **p >= th).count() as f64;
            let r = tp / npos;
            let pr = tp / (tp + fp).max(1.0);
            let fpb = fp * npos / nneg;
            let prb = tp / (tp + fpb).max(1e-9);
            SweepRow {
                threshold: th,
                precision: pr,
                recall: r,
                f1: 2.0 * pr * r / (pr + r).max(1e-9),
                balanced_precision: prb,
                balanced_f1: 2.0 * prb * r / (prb + r).max(1e-9),
                false_positive_rate: fp / nneg,
            }
        })
        .collect()
}
