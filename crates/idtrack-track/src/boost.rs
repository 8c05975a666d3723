//! AdaBoost over decision stumps, the leg classifier of Arras, Mozos and Burgard (ICRA 2007), as
//! an alternative to the random forest behind the same [`LegClassifier`] trait. Discrete AdaBoost
//! (Freund and Schapire): each round picks the stump (feature, threshold, direction) with the
//! least weighted error on the quantile histograms of [`crate::forest`] and reweights the samples
//! it gets wrong. The score `F(x) = sum alpha_t h_t(x)` becomes a probability with the logistic
//! link `1 / (1 + exp(-2 F))` (Friedman, Hastie and Tibshirani 2000), so the tracker can threshold
//! and average it like the forest's vote fraction.

use crate::features::{LegFeatures, FEATURE_NAMES, NUM_FEATURES};
use crate::forest::{bin_features, LegClassifier, ModelError, ModelMeta};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub(crate) const FORMAT: &str = "idtrack-leg-adaboost-v1";

/// Training parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BoostParams {
    /// Boosting rounds (stumps). Arras et al. report saturation after about 100-200.
    pub rounds: usize,
    /// Histogram bins per feature (candidate thresholds).
    pub bins: usize,
    /// Start with both classes at equal total weight.
    pub balance_classes: bool,
}

impl Default for BoostParams {
    fn default() -> Self {
        BoostParams {
            rounds: 300,
            bins: 64,
            balance_classes: true,
        }
    }
}

/// `h(x) = +1` (leg) when `polarity * (x[feature] - threshold) > 0`, else `-1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Stump {
    #[serde(rename = "f")]
    feature: u8,
    #[serde(rename = "t")]
    threshold: f32,
    /// +1: leg above the threshold; -1: leg at or below it.
    #[serde(rename = "s")]
    polarity: i8,
    #[serde(rename = "a")]
    alpha: f32,
}

impl Stump {
    fn vote(&self, x: &[f64; NUM_FEATURES]) -> f64 {
        let above = x[self.feature as usize] > self.threshold as f64;
        if above == (self.polarity > 0) {
            1.0
        } else {
            -1.0
        }
    }
}

/// A trained AdaBoost classifier over [`LegFeatures`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoostedStumps {
    format: String,
    feature_names: Vec<String>,
    pub meta: ModelMeta,
    pub params: BoostParams,
    stumps: Vec<Stump>,
}

impl BoostedStumps {
    /// Trains on `x`, `y` (true = leg) with optional per-sample weights (empty: all 1).
    pub fn train(
        x: &[LegFeatures],
        y: &[bool],
        sample_weight: &[f64],
        params: &BoostParams,
    ) -> BoostedStumps {
        let n = x.len().min(y.len());
        let (edges, binned) = bin_features(&x[..n], params.bins.clamp(2, 255));
        let sw = |i: usize| sample_weight.get(i).copied().unwrap_or(1.0).max(0.0);
        let mut w: Vec<f64> = (0..n).map(sw).collect();
        if params.balance_classes {
            let wp: f64 = (0..n).filter(|&i| y[i]).map(|i| w[i]).sum();
            let wn: f64 = (0..n).filter(|&i| !y[i]).map(|i| w[i]).sum();
            if wp > 0.0 && wn > 0.0 {
                for i in 0..n {
                    w[i] /= if y[i] { 2.0 * wp } else { 2.0 * wn };
                }
            }
        }
        let mut stumps = Vec::with_capacity(params.rounds);
        let mut hist = vec![[0.0f64; 2]; 256];
        for _ in 0..params.rounds {
            let total: f64 = w.iter().sum();
            if total <= 0.0 || n == 0 {
                break;
            }
            for v in w.iter_mut() {
                *v /= total;
            }
            let wpos: f64 = (0..n).filter(|&i| y[i]).map(|i| w[i]).sum();
            // Best stump: error of "leg above bin b" is (positives at or below) + (negatives above).
            let mut best: Option<(f64, usize, usize, i8)> = None;
            for f in 0..NUM_FEATURES {
                let nb = edges[f].len() + 1;
                if nb < 2 {
                    continue;
                }
                for h in hist.iter_mut().take(nb) {
                    *h = [0.0, 0.0];
                }
                for i in 0..n {
                    hist[binned[i][f] as usize][y[i] as usize] += w[i];
                }
                let (mut lpos, mut lneg) = (0.0, 0.0);
                let wneg = 1.0 - wpos;
                for (b, h) in hist.iter().enumerate().take(nb - 1) {
                    lneg += h[0];
                    lpos += h[1];
                    let err_above = lpos + (wneg - lneg);
                    for (err, pol) in [(err_above, 1i8), (1.0 - err_above, -1i8)] {
                        if best.is_none_or(|(e, ..)| err < e) {
                            best = Some((err, f, b, pol));
                        }
                    }
                }
            }
            let Some((err, f, b, pol)) = best else {
                break;
            };
            let err = err.clamp(1e-10, 1.0 - 1e-10);
            if err >= 0.5 {
                break;
            }
            let alpha = 0.5 * ((1.0 - err) / err).ln();
            let st = Stump {
                feature: f as u8,
                threshold: edges[f][b] as f32,
                polarity: pol,
                alpha: alpha as f32,
            };
            for i in 0..n {
                let above = binned[i][f] as usize > b;
                let says_leg = above == (pol > 0);
                let m = if says_leg == y[i] { -alpha } else { alpha };
                w[i] *= m.exp();
            }
            stumps.push(st);
        }
        BoostedStumps {
            format: FORMAT.into(),
            feature_names: FEATURE_NAMES.iter().map(|s| s.to_string()).collect(),
            meta: ModelMeta::default(),
            params: *params,
            stumps,
        }
    }

    pub fn n_stumps(&self) -> usize {
        self.stumps.len()
    }

    /// The boosted score `F(x)`.
    pub fn score(&self, f: &LegFeatures) -> f64 {
        self.stumps
            .iter()
            .map(|s| s.alpha as f64 * s.vote(&f.0))
            .sum()
    }

    pub fn from_json(text: &str, source: &str) -> Result<BoostedStumps, ModelError> {
        let m: BoostedStumps = serde_json::from_str(text).map_err(|e| ModelError::Parse {
            path: source.into(),
            source: e,
        })?;
        let bad = |field: &str, message: String| ModelError::Invalid {
            path: source.into(),
            field: field.into(),
            message,
        };
        if m.format != FORMAT {
            return Err(bad(
                "format",
                format!("expected `{FORMAT}`, found `{}`", m.format),
            ));
        }
        let mut m = m;
        let map = crate::forest::feature_map(&m.feature_names, source)?;
        if m.stumps.is_empty() {
            return Err(bad("stumps", "no stumps".into()));
        }
        for (i, s) in m.stumps.iter().enumerate() {
            if s.feature as usize >= map.len()
                || !s.alpha.is_finite()
                || !s.threshold.is_finite()
                || (s.polarity != 1 && s.polarity != -1)
            {
                return Err(bad(&format!("stumps[{i}]"), format!("invalid stump {s:?}")));
            }
        }
        for s in m.stumps.iter_mut() {
            s.feature = map[s.feature as usize];
        }
        m.feature_names = FEATURE_NAMES.iter().map(|s| s.to_string()).collect();
        Ok(m)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("stumps serialise")
    }

    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        std::fs::write(path, self.to_json()).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            source: e,
        })
    }
}

impl LegClassifier for BoostedStumps {
    fn probability(&self, f: &LegFeatures) -> f64 {
        1.0 / (1.0 + (-2.0 * self.score(f)).exp())
    }
}
