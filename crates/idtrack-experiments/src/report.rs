//! Results across seeds: the paper's tables with its own numbers beside ours, `results.json`, the
//! Markdown report and the bar charts.

use crate::scoring::RunMetrics;
use crate::Method;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// How the robot ended a closed-loop run (Exp 3-5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FollowOutcome {
    /// Distance robot to target (or to the closest person for Exp 4) at the end, metres.
    pub final_target_distance_m: f64,
    /// Target in front (within 45 deg) and within 1.5 m (Exp 5), or faced within 20 deg (Exp 3),
    /// at the end of the run.
    pub following_at_end: bool,
    /// Closest laser return seen during the run, metres.
    pub min_clearance_m: f64,
    /// Share of commands that were stops for a lost target / uncertain identity / safety.
    pub stopped_target_lost: f64,
    pub stopped_identity_uncertain: f64,
    pub stopped_safety: f64,
}

/// One method on one seed of one experiment: every scalar metric under its `results.json` name
/// (so results read back from that file are the same as the ones computed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    pub seed: u64,
    /// The metrics by name; `NaN` where a ratio has no denominator.
    pub values: BTreeMap<String, f64>,
    /// Wall-clock seconds of the run (simulation and all perception).
    pub wall_s: f64,
    /// What the method's fusion stage counted (faces assigned, handovers, ...).
    #[serde(default)]
    pub diagnostics: BTreeMap<String, f64>,
    /// The metrics in full (per person too) and the end of a closed-loop run; `None` for
    /// results read back from `results.json`, which holds `values` only.
    #[serde(skip)]
    pub metrics: Option<RunMetrics>,
    #[serde(skip)]
    pub follow: Option<FollowOutcome>,
}

impl SeedResult {
    pub fn new(
        seed: u64,
        metrics: &RunMetrics,
        follow: Option<&FollowOutcome>,
        wall_s: f64,
        diagnostics: BTreeMap<String, f64>,
    ) -> Self {
        SeedResult {
            seed,
            values: flatten(metrics, follow),
            wall_s,
            diagnostics,
            metrics: Some(metrics.clone()),
            follow: follow.cloned(),
        }
    }

    /// Every scalar metric under its JSON name.
    pub fn flat(&self) -> BTreeMap<String, f64> {
        self.values.clone()
    }
}

/// The metrics of one run by their JSON names.
fn flatten(metrics: &RunMetrics, follow: Option<&FollowOutcome>) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    let mut put = |v: Value| {
        if let Value::Object(m) = v {
            for (k, v) in m {
                if let Some(x) = v.as_f64() {
                    out.insert(k, x);
                } else if v.is_null() {
                    out.insert(k, f64::NAN);
                }
            }
        }
    };
    put(serde_json::to_value(&metrics.mot).unwrap_or(Value::Null));
    put(serde_json::to_value(&metrics.identity).unwrap_or(Value::Null));
    if let Some(f) = follow {
        put(json!({
            "final_target_distance_m": f.final_target_distance_m,
            "following_at_end": if f.following_at_end { 1.0 } else { 0.0 },
            "min_clearance_m": f.min_clearance_m,
            "stopped_target_lost": f.stopped_target_lost,
            "stopped_identity_uncertain": f.stopped_identity_uncertain,
            "stopped_safety": f.stopped_safety,
        }));
    }
    out.insert("mota_strict".into(), metrics.mota_strict);
    if let Some(t) = &metrics.tracker_mot {
        out.insert("tracker_mota".into(), t.mota);
        out.insert(
            "tracker_num_false_positives".into(),
            t.num_false_positives as f64,
        );
        out.insert("tracker_num_switches".into(), t.num_switches as f64);
    }
    out.insert("frames".into(), metrics.frames as f64);
    out
}

/// Mean and (sample) standard deviation over the finite values; NaN when there are none.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = f.iter().sum::<f64>() / f.len() as f64;
    let s = if f.len() > 1 {
        (f.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (f.len() - 1) as f64).sqrt()
    } else {
        0.0
    };
    (m, s)
}

/// All results of an `idtrack experiments` run.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Results {
    /// exp -> method -> per-seed results.
    pub runs: BTreeMap<String, BTreeMap<String, Vec<SeedResult>>>,
    /// Describes the run: faces mode, seeds, duration, parameters' provenance.
    pub settings: BTreeMap<String, String>,
}

/// The paper's numbers (Table I, Table II, Sec. VI) for the three methods it has.
pub mod paper {
    /// Table I, average absolute tracking error (m), Exp 1-5: FaceNet, SPENCER, proposed.
    pub const TABLE1: [(&str, [f64; 5]); 3] = [
        ("facenet_depth", [1.06, 1.14, 3.87, 9.28, 8.08]),
        ("tracker_first_frame_ids", [0.69, 2.14, 1.86, 2.01, 2.13]),
        ("snnts", [0.51, 1.17, 1.52, 1.69, 2.35]),
    ];
    /// Table I's "Average" row.
    pub const TABLE1_AVG: [(&str, f64); 3] = [
        ("facenet_depth", 4.68),
        ("tracker_first_frame_ids", 1.77),
        ("snnts", 1.47),
    ];
    /// Table II: (method, MOTP m, MOTA fraction).
    pub const TABLE2: [(&str, f64, f64); 3] = [
        ("facenet_depth", 0.288, 0.296),
        ("tracker_first_frame_ids", 0.185, 0.237),
        ("snnts", 0.216, 0.430),
    ];
    /// Sec. VI: the proposed method tracks the target correctly "approximately 90%" of Exp 5.
    pub const EXP5_TARGET_CORRECT: f64 = 0.90;

    pub fn table1(method: &str, exp: usize) -> Option<f64> {
        TABLE1
            .iter()
            .find(|(m, _)| *m == method)
            .map(|(_, v)| v[exp])
    }
    pub fn table1_avg(method: &str) -> Option<f64> {
        TABLE1_AVG
            .iter()
            .find(|(m, _)| *m == method)
            .map(|(_, v)| *v)
    }
    pub fn table2(method: &str) -> Option<(f64, f64)> {
        TABLE2
            .iter()
            .find(|(m, _, _)| *m == method)
            .map(|(_, p, a)| (*p, *a))
    }
}

pub const EXPS: [&str; 5] = ["exp1", "exp2", "exp3", "exp4", "exp5"];
/// Run by default beside the paper's five and reported with them, but not averaged into Table I
/// and II: `exp5_crossing`, Exp 5 with the others crossing between robot and target about every
/// 3 s (a stress test; the paper's people cross "on occasions"), and `exp5_target_leaves`, Exp 5
/// with the target itself stepping out of view and back once per loop (re-identifying the target).
pub const EXTRA_EXPS: [&str; 2] = ["exp5_crossing", "exp5_target_leaves"];

/// One of [`Results::checks`] with how often it holds seed by seed: a check that holds on the mean
/// but on few seeds alone says little about one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckSpread {
    pub text: String,
    /// Holds on the means over all seeds.
    pub ok: bool,
    /// Seeds on which it holds on that seed's results alone.
    pub seeds_ok: usize,
    pub seeds: usize,
}

impl Results {
    /// Every seed that was run, sorted.
    pub fn all_seeds(&self) -> Vec<u64> {
        let mut v: Vec<u64> = self
            .runs
            .values()
            .flat_map(|m| m.values())
            .flat_map(|r| r.iter().map(|s| s.seed))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// These results restricted to one seed.
    pub fn only_seed(&self, seed: u64) -> Results {
        let runs = self
            .runs
            .iter()
            .map(|(exp, methods)| {
                let m = methods
                    .iter()
                    .map(|(k, r)| {
                        (
                            k.clone(),
                            r.iter().filter(|s| s.seed == seed).cloned().collect(),
                        )
                    })
                    .collect();
                (exp.clone(), m)
            })
            .collect();
        Results {
            runs,
            settings: self.settings.clone(),
        }
    }

    /// [`Results::checks`], each with the number of seeds on which it holds by itself.
    pub fn checks_by_seed(&self) -> Vec<CheckSpread> {
        let seeds = self.all_seeds();
        let per_seed: Vec<Vec<bool>> = seeds
            .iter()
            .map(|&s| {
                self.only_seed(s)
                    .checks()
                    .into_iter()
                    .map(|c| c.1)
                    .collect()
            })
            .collect();
        self.checks()
            .into_iter()
            .enumerate()
            .map(|(i, (text, ok))| CheckSpread {
                text,
                ok,
                seeds_ok: per_seed
                    .iter()
                    .filter(|c| c.get(i).copied().unwrap_or(false))
                    .count(),
                seeds: seeds.len(),
            })
            .collect()
    }

    fn seeds(&self, exp: &str, m: Method) -> &[SeedResult] {
        self.runs
            .get(exp)
            .and_then(|e| e.get(m.key()))
            .map(|v| v.as_slice())
            .unwrap_or(&[])
    }

    /// Mean and spread of one metric of one method in one experiment.
    pub fn stat(&self, exp: &str, m: Method, key: &str) -> (f64, f64) {
        let v: Vec<f64> = self
            .seeds(exp, m)
            .iter()
            .map(|s| s.flat().get(key).copied().unwrap_or(f64::NAN))
            .collect();
        mean_std(&v)
    }

    /// A metric averaged over the experiments that were run: per seed index the mean over
    /// experiments, then mean and spread over seeds.
    pub fn stat_over_exps(&self, m: Method, key: &str) -> (f64, f64) {
        let exps: Vec<&str> = EXPS
            .iter()
            .copied()
            .filter(|e| !self.seeds(e, m).is_empty())
            .collect();
        if exps.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        let n = exps
            .iter()
            .map(|e| self.seeds(e, m).len())
            .min()
            .unwrap_or(0);
        let per_seed: Vec<f64> = (0..n)
            .map(|i| {
                let v: Vec<f64> = exps
                    .iter()
                    .map(|e| {
                        self.seeds(e, m)[i]
                            .flat()
                            .get(key)
                            .copied()
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                mean_std(&v).0
            })
            .collect();
        mean_std(&per_seed)
    }

    /// The experiments that were run: the paper's five in order, then the others by name.
    pub fn exps(&self) -> Vec<&str> {
        let mut v: Vec<&str> = EXPS
            .iter()
            .copied()
            .filter(|e| self.runs.contains_key(*e))
            .collect();
        v.extend(
            self.runs
                .keys()
                .map(String::as_str)
                .filter(|e| !EXPS.contains(e)),
        );
        v
    }

    /// `results.json`: exp -> method -> metric means over seeds, plus `std`, `per_seed`,
    /// `seeds` and, for real faces, `face_cost` (what the face search did and cost).
    pub fn to_json(&self) -> Value {
        let mut root = Map::new();
        for (exp, methods) in &self.runs {
            let mut em = Map::new();
            for (mkey, seeds) in methods {
                let flats: Vec<BTreeMap<String, f64>> = seeds.iter().map(|s| s.flat()).collect();
                let mut keys: Vec<&String> = flats.iter().flat_map(|f| f.keys()).collect();
                keys.sort();
                keys.dedup();
                let mut means = Map::new();
                let mut stds = Map::new();
                let mut per_seed = Map::new();
                for k in keys {
                    let v: Vec<f64> = flats
                        .iter()
                        .map(|f| f.get(k).copied().unwrap_or(f64::NAN))
                        .collect();
                    let (m, s) = mean_std(&v);
                    means.insert(k.clone(), num(m));
                    stds.insert(k.clone(), num(s));
                    per_seed.insert(k.clone(), Value::Array(v.into_iter().map(num).collect()));
                }
                means.insert("std".into(), Value::Object(stds));
                // The values behind each mean, in the order of `seeds` (one bad seed is easy to
                // find, and a mean can be recomputed over a subset).
                means.insert("per_seed".into(), Value::Object(per_seed));
                means.insert(
                    "seeds".into(),
                    json!(seeds.iter().map(|s| s.seed).collect::<Vec<_>>()),
                );
                means.insert(
                    "wall_s".into(),
                    json!(seeds.iter().map(|s| s.wall_s).sum::<f64>()),
                );
                if let Some(cost) = face_cost(seeds) {
                    means.insert("face_cost".into(), cost);
                }
                em.insert(mkey.clone(), Value::Object(means));
            }
            root.insert(exp.clone(), Value::Object(em));
        }
        root.insert("settings".into(), json!(self.settings));
        root.insert("checks".into(), json!(self.checks_by_seed()));
        Value::Object(root)
    }

    /// Results read back from a `results.json` ([`Results::to_json`]): the per-seed values of
    /// every metric, the seeds and the settings, so the tables, checks and charts come out as
    /// the run that wrote it made them. `source` names the file in errors.
    pub fn from_json(v: &Value, source: &str) -> anyhow::Result<Results> {
        use anyhow::{bail, Context};
        let Value::Object(root) = v else {
            bail!("{source}: expected a JSON object (an `idtrack experiments` results.json)");
        };
        let mut out = Results::default();
        for (exp, methods) in root {
            match exp.as_str() {
                "checks" => continue,
                "settings" => {
                    out.settings = serde_json::from_value(methods.clone())
                        .with_context(|| format!("{source}: settings"))?;
                    continue;
                }
                _ => {}
            }
            let Value::Object(methods) = methods else {
                bail!("{source}: {exp}: expected an object of methods");
            };
            let mut em = BTreeMap::new();
            for (m, v) in methods {
                let field = |f: &str| {
                    v.get(f)
                        .with_context(|| format!("{source}: {exp}.{m}: no field `{f}`"))
                };
                let seeds: Vec<u64> = serde_json::from_value(field("seeds")?.clone())
                    .with_context(|| format!("{source}: {exp}.{m}.seeds"))?;
                let Value::Object(per_seed) = field("per_seed")? else {
                    bail!("{source}: {exp}.{m}.per_seed: expected an object");
                };
                let wall = field("wall_s")?.as_f64().unwrap_or(f64::NAN);
                let mut rows: Vec<SeedResult> = seeds
                    .iter()
                    .map(|&seed| SeedResult {
                        seed,
                        values: BTreeMap::new(),
                        wall_s: wall / seeds.len().max(1) as f64,
                        diagnostics: BTreeMap::new(),
                        metrics: None,
                        follow: None,
                    })
                    .collect();
                for (key, vals) in per_seed {
                    let Value::Array(vals) = vals else {
                        bail!("{source}: {exp}.{m}.per_seed.{key}: expected an array");
                    };
                    if vals.len() != rows.len() {
                        bail!(
                            "{source}: {exp}.{m}.per_seed.{key}: {} values for {} seeds",
                            vals.len(),
                            rows.len()
                        );
                    }
                    for (row, x) in rows.iter_mut().zip(vals) {
                        let x = match x {
                            Value::Null => f64::NAN,
                            x => x.as_f64().with_context(|| {
                                format!("{source}: {exp}.{m}.per_seed.{key}: not a number: {x}")
                            })?,
                        };
                        row.values.insert(key.clone(), x);
                    }
                }
                em.insert(m.clone(), rows);
            }
            out.runs.insert(exp.clone(), em);
        }
        Ok(out)
    }

    /// Table I: mean absolute tracking error per experiment, ours (mean ± spread) and the paper's.
    pub fn table1(&self) -> String {
        let mut s = String::new();
        let ms = Method::ALL;
        let _ = write!(s, "| Table I: mean abs. error (m) |");
        for m in ms {
            let _ = write!(s, " {} |", m.label());
        }
        s.push('\n');
        s.push_str(&"|---".repeat(ms.len() + 1));
        s.push_str("|\n");
        for (i, exp) in EXPS.iter().enumerate() {
            if !self.runs.contains_key(*exp) {
                continue;
            }
            let _ = write!(s, "| Exp {} |", i + 1);
            for m in ms {
                let (v, sd) = self.stat(exp, m, "mean_abs_error_m");
                let _ = write!(
                    s,
                    " {} |",
                    cell(v, sd, paper::table1(m.key(), i), 2, 1.0, "")
                );
            }
            s.push('\n');
        }
        let _ = write!(s, "| Average |");
        for m in ms {
            let (v, sd) = self.stat_over_exps(m, "mean_abs_error_m");
            let _ = write!(
                s,
                " {} |",
                cell(v, sd, paper::table1_avg(m.key()), 2, 1.0, "")
            );
        }
        s.push('\n');
        s
    }

    /// Table II: MOTP and MOTA averaged over the experiments, ours and the paper's.
    pub fn table2(&self) -> String {
        let mut s = String::new();
        let ms = Method::ALL;
        let _ = write!(s, "| Table II: CLEAR-MOT, mean over experiments |");
        for m in ms {
            let _ = write!(s, " {} |", m.label());
        }
        s.push('\n');
        s.push_str(&"|---".repeat(ms.len() + 1));
        s.push_str("|\n");
        for (row, key, digits, scale, unit) in [
            ("MOTP (m)", "motp", 3, 1.0, ""),
            ("MOTA (%)", "mota", 1, 100.0, ""),
        ] {
            let _ = write!(s, "| {row} |");
            for m in ms {
                let (v, sd) = self.stat_over_exps(m, key);
                let p = paper::table2(m.key()).map(|(p, a)| if key == "motp" { p } else { a });
                let _ = write!(s, " {} |", cell(v, sd, p, digits, scale, unit));
            }
            s.push('\n');
        }
        s
    }

    /// Everything else we measure, per experiment.
    pub fn table_extra(&self) -> String {
        let mut s = String::new();
        let cols: [(&str, &str, usize, f64); 9] = [
            ("MOTA %", "mota", 1, 100.0),
            ("strict MOTA %", "mota_strict", 1, 100.0),
            ("IDF1 %", "idf1", 1, 100.0),
            ("ID sw.", "num_switches", 1, 1.0),
            ("all correct %", "frames_all_correct", 1, 100.0),
            ("incorrect %", "frames_incorrect", 1, 100.0),
            ("missed %", "frames_missed", 1, 100.0),
            ("target correct %", "target_frames_correct", 1, 100.0),
            ("following at end", "following_at_end", 2, 1.0),
        ];
        let _ = write!(s, "| exp | method |");
        for c in cols {
            let _ = write!(s, " {} |", c.0);
        }
        s.push('\n');
        s.push_str(&"|---".repeat(cols.len() + 2));
        s.push_str("|\n");
        for exp in self.exps() {
            for m in Method::ALL {
                if self.seeds(exp, m).is_empty() {
                    continue;
                }
                let _ = write!(s, "| {exp} | {} |", m.key());
                for c in cols {
                    let (v, sd) = self.stat(exp, m, c.1);
                    let _ = write!(s, " {} |", cell(v, sd, None, c.2, c.3, ""));
                }
                s.push('\n');
            }
        }
        s
    }

    /// The acceptance checks, computed from the results.
    pub fn checks(&self) -> Vec<(String, bool)> {
        let mota = |m| self.stat_over_exps(m, "mota").0;
        let mut out = Vec::new();
        let (s, a, b, i) = (
            mota(Method::Snnts),
            mota(Method::FaceDepth),
            mota(Method::FirstFrameIds),
            mota(Method::Improved),
        );
        out.push((
            format!(
                "SNNTS MOTA {:.1}% > both baselines ({:.1}%, {:.1}%), mean over experiments",
                100.0 * s,
                100.0 * a,
                100.0 * b
            ),
            s > a && s > b,
        ));
        if self.runs.contains_key("exp5") {
            let (t, _) = self.stat("exp5", Method::Snnts, "target_frames_correct");
            out.push((
                format!(
                    "SNNTS tracks the Exp 5 target correctly in {:.1}% of frames (>= 90%)",
                    100.0 * t
                ),
                t >= 0.9,
            ));
            let (f, _) = self.stat("exp5", Method::Snnts, "following_at_end");
            out.push((
                format!(
                    "SNNTS robot still follows the target at the end of Exp 5 in {:.0}% of seeds",
                    100.0 * f
                ),
                f >= 0.999,
            ));
        }
        out.push((
            format!(
                "improved MOTA {:.1}% > SNNTS {:.1}% (margin {:+.1} points)",
                100.0 * i,
                100.0 * s,
                100.0 * (i - s)
            ),
            i > s,
        ));
        let tc = |m| {
            let v: Vec<f64> = ["exp3", "exp5"]
                .iter()
                .filter(|e| self.runs.contains_key(**e))
                .map(|e| self.stat(e, m, "target_frames_correct").0)
                .collect();
            mean_std(&v).0
        };
        let (ti, ts) = (tc(Method::Improved), tc(Method::Snnts));
        if ti.is_finite() && ts.is_finite() {
            out.push((
                format!(
                    "improved target-correct frames {:.1}% > SNNTS {:.1}% (Exp 3 and 5; margin {:+.1} points)",
                    100.0 * ti,
                    100.0 * ts,
                    100.0 * (ti - ts)
                ),
                ti > ts,
            ));
        }
        out
    }

    /// The Markdown report.
    pub fn markdown(&self, charts: &[String]) -> String {
        let mut s = String::new();
        s.push_str("# idtrack experiments: the paper's five experiments in the simulator\n\n");
        s.push_str("## Settings\n\n");
        for (k, v) in &self.settings {
            let _ = writeln!(s, "- **{k}**: {v}");
        }
        s.push_str(
            "\nCells are `ours mean ± spread over seeds (paper)`. Methods: `facenet_depth` (the \
paper's \"FaceNet\": faces placed by depth), `tracker_first_frame_ids` (\"SPENCER\": tracker named \
by hand at the first frame), `snnts` (the paper's method), `improved` (ours, not in the paper).\n\n",
        );
        s.push_str(&self.table1());
        s.push('\n');
        s.push_str(&self.table2());
        s.push_str("\n## All metrics\n\n");
        if self.exps().iter().any(|e| !EXPS.contains(e)) {
            s.push_str(
                "Rows other than exp1..exp5 are not the paper's experiments and are not in the \
averages of Table I and II (`exp5_crossing`: Exp 5 with the two others crossing between robot and \
target about every 3 s, a stress test; `exp5_target_leaves`: Exp 5 with the target stepping out \
of view behind the screen and back once per loop).\n\n",
            );
        }
        s.push_str(&self.table_extra());
        s.push_str("\n## Checks: the paper's comparison\n\n");
        for c in self.checks_by_seed() {
            let _ = writeln!(
                s,
                "- [{}] {} (holds in {} of {} seeds on its own)",
                if c.ok { "x" } else { " " },
                c.text,
                c.seeds_ok,
                c.seeds
            );
        }
        if !charts.is_empty() {
            s.push_str("\n## Charts\n\n");
            for c in charts {
                let _ = writeln!(s, "![{c}]({c})\n");
            }
        }
        s
    }

    /// Write `results.json`, `report.md` and the charts into `dir`.
    pub fn write(&self, dir: &Path) -> anyhow::Result<Vec<String>> {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
        let json_path = dir.join("results.json");
        std::fs::write(&json_path, serde_json::to_string_pretty(&self.to_json())?)
            .map_err(|e| anyhow::anyhow!("{}: {e}", json_path.display()))?;
        self.write_report(dir)
    }

    /// Write `report.md` and the charts into `dir` (what `idtrack report` makes from a
    /// `results.json`). Returns the charts written.
    pub fn write_report(&self, dir: &Path) -> anyhow::Result<Vec<String>> {
        std::fs::create_dir_all(dir).map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
        let mut charts = Vec::new();
        match crate::charts::frame_categories(self, &dir.join("frame_categories.png")) {
            Ok(()) => charts.push("frame_categories.png".to_string()),
            Err(e) => eprintln!("warning: chart frame_categories.png not written: {e:#}"),
        }
        match crate::charts::mota_chart(self, &dir.join("clearmot.png")) {
            Ok(()) => charts.push("clearmot.png".to_string()),
            Err(e) => eprintln!("warning: chart clearmot.png not written: {e:#}"),
        }
        let md = dir.join("report.md");
        std::fs::write(&md, self.markdown(&charts))
            .map_err(|e| anyhow::anyhow!("{}: {e}", md.display()))?;
        Ok(charts)
    }
}

fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn cell(v: f64, sd: f64, paper: Option<f64>, digits: usize, scale: f64, unit: &str) -> String {
    let ours = if v.is_finite() {
        format!("{:.*} ± {:.*}{unit}", digits, v * scale, digits, sd * scale)
    } else {
        "n/a".to_string()
    };
    match paper {
        Some(p) => format!("{ours} ({:.*})", digits, p * scale),
        None => ours,
    }
}

/// The face source's counters of a method's seeds (`face_ms_per_frame`, `face_embeddings`, ...),
/// each the mean over seeds; `None` when no seed has any (the statistical model).
fn face_cost(seeds: &[SeedResult]) -> Option<Value> {
    let face = |k: &str| k.starts_with("face_") || k == "embeddings_skipped";
    let mut keys: Vec<&String> = seeds
        .iter()
        .flat_map(|s| s.diagnostics.keys())
        .filter(|k| face(k))
        .collect();
    keys.sort();
    keys.dedup();
    if keys.is_empty() {
        return None;
    }
    let mut m = Map::new();
    for k in keys {
        let v: Vec<f64> = seeds
            .iter()
            .map(|s| s.diagnostics.get(k).copied().unwrap_or(f64::NAN))
            .collect();
        m.insert(k.clone(), num(mean_std(&v).0));
    }
    Some(Value::Object(m))
}
