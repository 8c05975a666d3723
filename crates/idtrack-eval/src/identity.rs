//! The paper's identity-aware metrics, for estimates that carry a person's name
//! (`IdentifiedPerson`): mean absolute position error per named person, and the share of frames in
//! which all people were correctly tracked, someone was tracked as the wrong person, or someone was
//! not detected (Chan et al., Sec. V, Fig. 6 and Table I), for all people and for a target person.
//!
//! The paper does not define these precisely; our definitions (also in `docs/eval.md`):
//!
//! * **Position error** of ground-truth person `P` in a frame: the ground-plane distance from `P`
//!   to the nearest estimate named `P`, whatever that distance is (a wrong track carrying `P`'s
//!   name is a large error, which is what the paper's "absolute tracking error" measures). Frames in
//!   which no estimate carries `P`'s name add no error; they are counted in `error_coverage`
//!   instead, so a method cannot look precise by naming nobody. `mean_abs_error_m` pools all
//!   (person, frame) pairs that have an estimate.
//! * **Outcome** of `P` in a frame, with the distance gate `gate` (default 0.75 m, the CLEAR-MOT
//!   gate):
//!   - `Correct`: an estimate named `P` lies within the gate of `P`;
//!   - `Incorrect`: not correct, and either `P`'s name is placed elsewhere (an estimate named `P`
//!     exists beyond the gate), or an estimate with another name `Q` lies within the gate of `P`
//!     and is not explained by `Q` standing within the gate of it (so two people standing close
//!     together, each correctly named, are both correct, and a correct `Q` next to a missed `P`
//!     does not make `P` incorrect);
//!   - `Unidentified`: none of the above, but an unnamed estimate (no name, or
//!     `idtrack_core::UNKNOWN`) lies within the gate: the person is detected but not named;
//!   - `Missed`: no estimate about `P` at all.
//! * **Frame category** (frames with at least one ground-truth person): `Incorrect` if any person
//!   is incorrect, else `Missed` if any person is missed or unidentified, else `AllCorrect`.
//!   Wrong identity takes precedence over a miss because it is the more harmful error for a
//!   following robot (it follows the wrong person; a miss only makes it stop), and it matches the
//!   paper's wording "frames with incorrectly tracked person(s)" versus "person(s) not detected at
//!   all". An unidentified person counts as missed: the system says nothing false about them, but
//!   it does not detect them *as that person*.

use crate::error::EvalError;
use nalgebra::Point2;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};

/// Configuration of [`IdentityScorer`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IdentityConfig {
    /// Distance (m) within which an estimate counts as being about a person. 0.75 m, the same
    /// gate as CLEAR-MOT (leg_tracker benchmarks).
    pub gate: f64,
    /// The person the robot follows (Exp 3 and Exp 5), scored alone as well.
    pub target: Option<String>,
}

impl Default for IdentityConfig {
    fn default() -> Self {
        IdentityConfig {
            gate: 0.75,
            target: None,
        }
    }
}

/// How one ground-truth person was tracked in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PersonOutcome {
    Correct,
    Incorrect,
    Unidentified,
    Missed,
}

/// The category of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameCategory {
    AllCorrect,
    Incorrect,
    Missed,
    /// No ground-truth person in the frame: not counted in the fractions.
    NoPeople,
}

/// What one [`IdentityScorer::update`] found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameIdentity {
    pub category: FrameCategory,
    /// Per ground-truth person, in input order: outcome and position error (if named anywhere).
    pub people: Vec<(String, PersonOutcome, Option<f64>)>,
    /// The target's outcome, `None` when the target is not in the frame (or none is configured).
    pub target: Option<PersonOutcome>,
}

/// Per-person totals.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PersonIdentityStats {
    pub frames_present: u64,
    pub correct: u64,
    pub incorrect: u64,
    pub unidentified: u64,
    pub missed: u64,
    /// Frames with an estimate carrying this person's name.
    pub frames_with_estimate: u64,
    /// Mean position error over those frames, metres (`NaN` if none).
    pub mean_abs_error_m: f64,
}

/// Totals for the target person.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetIdentityStats {
    pub name: String,
    pub frames_present: u64,
    pub num_correct: u64,
    pub num_incorrect: u64,
    /// Missed or unidentified.
    pub num_missed: u64,
    /// Frames where the target is absent but an estimate carries its name.
    pub frames_named_while_absent: u64,
    pub mean_abs_error_m: f64,
}

/// The paper's identity metrics. Fractions are of frames with at least one person (or, for the
/// target, of frames where the target is present); `NaN` (JSON `null`) when there are none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IdentityMetrics {
    pub mean_abs_error_m: f64,
    /// Share of (person, frame) pairs with an estimate carrying the person's name.
    pub error_coverage: f64,
    pub frames_all_correct: f64,
    pub frames_incorrect: f64,
    pub frames_missed: f64,
    pub target_frames_correct: f64,
    pub target_frames_incorrect: f64,
    pub target_frames_missed: f64,
    pub num_identity_frames: u64,
    pub num_frames_with_people: u64,
    pub num_frames_all_correct: u64,
    pub num_frames_incorrect: u64,
    pub num_frames_missed: u64,
    pub per_person: BTreeMap<String, PersonIdentityStats>,
    pub target: Option<TargetIdentityStats>,
}

#[derive(Debug, Clone, Default)]
struct Acc {
    stats: PersonIdentityStats,
    err_sum: f64,
}

/// Online scorer of the paper's identity metrics: one [`update`](Self::update) per frame.
#[derive(Debug, Clone)]
pub struct IdentityScorer {
    cfg: IdentityConfig,
    frames: u64,
    with_people: u64,
    all_correct: u64,
    incorrect: u64,
    missed: u64,
    /// Ordered, so that sums over people run in one order and a run scores to the same bits.
    people: BTreeMap<String, Acc>,
    named_while_absent: u64,
}

fn is_named(n: Option<&str>) -> Option<&str> {
    n.filter(|s| !s.is_empty() && *s != idtrack_core::UNKNOWN)
}

fn d2(a: &Point2<f64>, b: &Point2<f64>) -> f64 {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    dx * dx + dy * dy
}

impl IdentityScorer {
    /// # Errors
    /// When the gate is not a finite distance >= 0.
    pub fn new(cfg: IdentityConfig) -> Result<Self, EvalError> {
        if !(cfg.gate.is_finite() && cfg.gate >= 0.0) {
            return Err(EvalError::Config {
                field: "gate",
                message: format!("must be a finite distance >= 0, got {}", cfg.gate),
            });
        }
        Ok(IdentityScorer {
            cfg,
            frames: 0,
            with_people: 0,
            all_correct: 0,
            incorrect: 0,
            missed: 0,
            people: BTreeMap::new(),
            named_while_absent: 0,
        })
    }

    pub fn config(&self) -> &IdentityConfig {
        &self.cfg
    }

    /// One frame: ground-truth people `(name, position)` and estimates `(name, position)` in the
    /// same frame of reference (metres). Estimate names `None`, `""` or `"unknown"` mean unnamed.
    ///
    /// # Errors
    /// A non-finite position, or the same ground-truth name twice in the frame.
    pub fn update(
        &mut self,
        gt: &[(&str, Point2<f64>)],
        est: &[(Option<&str>, Point2<f64>)],
    ) -> Result<FrameIdentity, EvalError> {
        for (n, p) in gt {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(EvalError::bad(
                    format!("ground truth person {n}"),
                    "position is not finite",
                ));
            }
        }
        for (i, (n, p)) in est.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(EvalError::bad(
                    format!("estimate {i} ({})", n.unwrap_or("unnamed")),
                    "position is not finite",
                ));
            }
        }
        for (i, (n, _)) in gt.iter().enumerate() {
            if gt[..i].iter().any(|(m, _)| m == n) {
                return Err(EvalError::bad(
                    format!("ground truth person {n}"),
                    "appears more than once in the frame",
                ));
            }
        }
        let g2 = self.cfg.gate * self.cfg.gate;
        self.frames += 1;

        let mut people = Vec::with_capacity(gt.len());
        for (name, p) in gt {
            let mut nearest_same: Option<f64> = None;
            let mut foreign_cover = false;
            let mut unnamed_cover = false;
            for (en, ep) in est {
                let d = d2(p, ep);
                match is_named(*en) {
                    Some(n) if n == *name => {
                        nearest_same = Some(nearest_same.map_or(d, |m: f64| m.min(d)));
                    }
                    Some(n) if d <= g2 => {
                        // Explained if the person called `n` stands within the gate of it.
                        let explained = gt.iter().any(|(gn, gp)| *gn == n && d2(gp, ep) <= g2);
                        if !explained {
                            foreign_cover = true;
                        }
                    }
                    None if d <= g2 => unnamed_cover = true,
                    _ => {}
                }
            }
            let outcome = match nearest_same {
                Some(d) if d <= g2 => PersonOutcome::Correct,
                Some(_) => PersonOutcome::Incorrect,
                None if foreign_cover => PersonOutcome::Incorrect,
                None if unnamed_cover => PersonOutcome::Unidentified,
                None => PersonOutcome::Missed,
            };
            let err = nearest_same.map(f64::sqrt);
            let acc = self.people.entry((*name).to_string()).or_default();
            acc.stats.frames_present += 1;
            match outcome {
                PersonOutcome::Correct => acc.stats.correct += 1,
                PersonOutcome::Incorrect => acc.stats.incorrect += 1,
                PersonOutcome::Unidentified => acc.stats.unidentified += 1,
                PersonOutcome::Missed => acc.stats.missed += 1,
            }
            if let Some(e) = err {
                acc.stats.frames_with_estimate += 1;
                acc.err_sum += e;
            }
            people.push(((*name).to_string(), outcome, err));
        }

        let category = if people.is_empty() {
            FrameCategory::NoPeople
        } else if people.iter().any(|p| p.1 == PersonOutcome::Incorrect) {
            FrameCategory::Incorrect
        } else if people.iter().any(|p| p.1 != PersonOutcome::Correct) {
            FrameCategory::Missed
        } else {
            FrameCategory::AllCorrect
        };
        match category {
            FrameCategory::NoPeople => {}
            FrameCategory::AllCorrect => self.all_correct += 1,
            FrameCategory::Incorrect => self.incorrect += 1,
            FrameCategory::Missed => self.missed += 1,
        }
        if category != FrameCategory::NoPeople {
            self.with_people += 1;
        }

        let target = self.cfg.target.as_deref().and_then(|t| {
            let o = people.iter().find(|p| p.0 == t).map(|p| p.1);
            if o.is_none() && est.iter().any(|(n, _)| is_named(*n) == Some(t)) {
                self.named_while_absent += 1;
            }
            o
        });
        Ok(FrameIdentity {
            category,
            people,
            target,
        })
    }

    /// The metrics over all frames so far.
    pub fn metrics(&self) -> IdentityMetrics {
        let frac = |a: u64, b: u64| a as f64 / b as f64;
        let mut per_person = BTreeMap::new();
        let (mut err_sum, mut err_n, mut present) = (0.0, 0u64, 0u64);
        for (name, acc) in &self.people {
            let mut s = acc.stats.clone();
            s.mean_abs_error_m = acc.err_sum / s.frames_with_estimate as f64;
            err_sum += acc.err_sum;
            err_n += s.frames_with_estimate;
            present += s.frames_present;
            per_person.insert(name.clone(), s);
        }
        let target = self.cfg.target.as_ref().map(|t| {
            let s = per_person.get(t).cloned().unwrap_or_default();
            TargetIdentityStats {
                name: t.clone(),
                frames_present: s.frames_present,
                num_correct: s.correct,
                num_incorrect: s.incorrect,
                num_missed: s.missed + s.unidentified,
                frames_named_while_absent: self.named_while_absent,
                mean_abs_error_m: s.mean_abs_error_m,
            }
        });
        let tf = |f: fn(&TargetIdentityStats) -> u64| {
            target
                .as_ref()
                .map_or(f64::NAN, |t| frac(f(t), t.frames_present))
        };
        IdentityMetrics {
            mean_abs_error_m: err_sum / err_n as f64,
            error_coverage: frac(err_n, present),
            frames_all_correct: frac(self.all_correct, self.with_people),
            frames_incorrect: frac(self.incorrect, self.with_people),
            frames_missed: frac(self.missed, self.with_people),
            target_frames_correct: tf(|t| t.num_correct),
            target_frames_incorrect: tf(|t| t.num_incorrect),
            target_frames_missed: tf(|t| t.num_missed),
            num_identity_frames: self.frames,
            num_frames_with_people: self.with_people,
            num_frames_all_correct: self.all_correct,
            num_frames_incorrect: self.incorrect,
            num_frames_missed: self.missed,
            per_person,
            target,
        }
    }
}

/// Stable numeric ids for names, so that named estimates can be scored with CLEAR-MOT with the
/// name as the hypothesis id (an identity-aware MOTA: a wrong name is a switch).
#[derive(Debug, Clone, Default)]
pub struct NameIds {
    ids: HashMap<String, u64>,
}

impl NameIds {
    pub fn new() -> Self {
        Self::default()
    }
    /// The id of `name`, allocating the next one (0, 1, 2, ...) on first use.
    pub fn id(&mut self, name: &str) -> u64 {
        let n = self.ids.len() as u64;
        *self.ids.entry(name.to_string()).or_insert(n)
    }
    pub fn get(&self, name: &str) -> Option<u64> {
        self.ids.get(name).copied()
    }
}
