//! `idtrack legs train|eval|inspect`: the command line and the reports; the labelling and
//! fitting are `idtrack_track::training`'s, the reading of the bags is in `legs_data`.
use super::legs_data::{load_samples, sim_samples, variants};
use super::load_model;
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use idtrack_io::Bag;
use idtrack_track::training::{
    cross_validate, fit, threshold_sweep, ClassifierKind, Design, FitConfig, FitStep, LoadStats,
    Sample, Variant,
};
use idtrack_track::{BinaryScores, ForestParams, LegDetector, LegDetectorConfig, LegFeatures};
use std::io::Write;
use std::path::PathBuf;

// Parsed once per run: the size of the biggest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
pub enum LegsCommand {
    /// Train the leg classifier (random forest) from the leg_tracker ROS1 bags and print held-out
    /// precision, recall and F1.
    Train(TrainArgs),
    /// Score a model on the held-out part of the same data.
    Eval(EvalArgs),
    /// Print a bag's scan geometry and the segments and leg probabilities of a few scans.
    Inspect(InspectArgs),
}

#[derive(Args)]
pub struct InspectArgs {
    pub bag: PathBuf,
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Scans to print (every N-th).
    #[arg(long, default_value_t = 100)]
    pub every: usize,
    #[arg(long)]
    pub model: Option<PathBuf>,
}

#[derive(Args, Clone)]
pub struct DataArgs {
    /// Folder with `positive_*_extracted.bag` (`/training_scan` + `/leg_cluster_positions`) and
    /// `negative_*.bag` (`/left_scan`, `/rear_scan`, `/right_scan`): the repository's
    /// `data/leg_tracker`, relative to the current folder (run from a clone).
    #[arg(long, default_value = "data/leg_tracker")]
    pub data: PathBuf,
    /// How positives are held out: `blocks` (time blocks within every bag, as the negatives) or
    /// `bag` (the whole bags named by --test-pos).
    #[arg(long, default_value = "blocks")]
    pub pos_split: String,
    /// Positive bags held out for testing with `--pos-split bag` (file names, comma separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "positive_7_extracted.bag"
    )]
    pub test_pos: Vec<String>,
    /// Negative scans are split by time blocks of this many seconds ...
    #[arg(long, default_value_t = 10.0, value_parser = crate::args::positive)]
    pub block_secs: f64,
    /// ... and every N-th block is held out for testing.
    #[arg(long, default_value_t = 5)]
    pub test_every: u64,
    /// A segment is a positive when its centroid is this close to a `/leg_cluster_positions` entry
    /// (leg_tracker's positions are centroids of the same clustering, so matches are near-exact).
    #[arg(long, default_value_t = 0.1, value_parser = crate::args::positive)]
    pub match_radius: f64,
    /// Only segments within this range (metres) are used, as the leg detector ignores the rest.
    #[arg(long, default_value_t = LegDetectorConfig::default().max_range, value_parser = crate::args::positive)]
    pub max_range: f64,
    /// Decision threshold on the forest's leg probability (default: the one the tracker uses).
    #[arg(long, default_value_t = LegDetectorConfig::default().min_confidence, value_parser = crate::args::finite)]
    pub threshold: f64,
    /// Also cross-validate over the time blocks (`legs train` only): fold j holds out every
    /// block with `index % test_every == j`; scores are pooled over all folds, so every real
    /// segment is scored once by a model that did not see its block.
    #[arg(long)]
    pub cv: bool,
    /// With `--cv`: cross-validate over the training blocks only (the held-out test blocks are
    /// left out entirely), for choosing hyper-parameters without looking at the test blocks.
    #[arg(long)]
    pub cv_train_only: bool,
}

#[derive(Args)]
pub struct TrainArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// Where to write the model (JSON).
    #[arg(long, default_value = "legs_forest.json")]
    pub out: PathBuf,
    /// `forest` (random forest, as SPENCER and leg_tracker) or `adaboost` (boosted decision
    /// stumps, as Arras et al. 2007).
    #[arg(long, default_value = "forest")]
    pub classifier: String,
    /// AdaBoost rounds (stumps).
    #[arg(long, default_value_t = idtrack_track::BoostParams::default().rounds)]
    pub rounds: usize,
    #[arg(long, default_value_t = ForestParams::default().n_trees)]
    pub trees: usize,
    #[arg(long, default_value_t = ForestParams::default().max_depth)]
    pub max_depth: usize,
    #[arg(long, default_value_t = ForestParams::default().min_samples_leaf)]
    pub min_leaf: usize,
    /// Candidate features per split (0: round(sqrt(features))).
    #[arg(long, default_value_t = ForestParams::default().max_features)]
    pub max_features: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Training-only augmentation: also learn from the scans with every k-th beam kept, for each k
    /// listed, so the model works on coarser scanners than the 0.33 deg training data.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub decimate: Vec<usize>,
    /// Training-only augmentation: also learn from the scans with Gaussian range noise of this
    /// fraction of the range added (standard deviation; 0 = as recorded), for each value listed
    /// and each `--decimate` factor, so the model works on noisier scanners than the training
    /// data (whose leg returns at 3-4 m lie within a few mm of a circle; an RPLIDAR's scatter
    /// by 1-2 cm).
    #[arg(long, value_delimiter = ',', default_value = "0", value_parser = crate::args::non_negative)]
    pub range_noise: Vec<f64>,
    /// Features to leave out (comma separated names; they are zeroed so no tree can split on them).
    #[arg(long, value_delimiter = ',')]
    pub drop_features: Vec<String>,
    /// Hard-negative mining: after a first fit, training negatives the model calls legs
    /// (p >= threshold) get this much more weight and the model is fitted again (1: off).
    #[arg(long, default_value_t = 1.0, value_parser = crate::args::non_negative)]
    pub hard_negative_weight: f64,
    /// Do not reweight the classes to equal total weight.
    #[arg(long)]
    pub no_balance: bool,
    /// Also write every sample's features as CSV (label, test flag, features) for inspection.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Extra training data from the simulator: labelled segments of these scenarios (built-in
    /// names or TOML files; training only, the held-out set stays the real data).
    #[arg(long, value_delimiter = ',')]
    pub sim: Vec<String>,
    /// Simulated seconds per `--sim` scenario.
    #[arg(long, default_value_t = 60.0, value_parser = crate::args::positive)]
    pub sim_seconds: f64,
    /// Weight of each simulated sample relative to a real one.
    #[arg(long, default_value_t = 1.0, value_parser = crate::args::non_negative)]
    pub sim_weight: f64,
}

#[derive(Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub data: DataArgs,
    /// Model file (default: the built-in model).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

pub fn legs(c: LegsCommand) -> Result<()> {
    match c {
        LegsCommand::Train(a) => train(a),
        LegsCommand::Eval(a) => eval(a),
        LegsCommand::Inspect(a) => inspect(a),
    }
}

fn split_desc(d: &DataArgs) -> String {
    let pos = if d.pos_split == "bag" {
        format!("positives by bag (test: {})", d.test_pos.join(","))
    } else {
        "positives by time blocks within each bag".to_string()
    };
    format!(
        "{pos}, negatives by time blocks; blocks of {} s, every {}th block is test; match radius {} m",
        d.block_secs, d.test_every, d.match_radius
    )
}

/// Precision/recall at several thresholds, and the same with the held-out negatives reweighted to
/// as many as the positives (a balanced test set, the usual way detector papers report F1).
fn print_sweep(p: &[f64], y: &[bool]) {
    for r in threshold_sweep(p, y) {
        eprintln!(
            "  threshold {:.1}: precision {:.3} recall {:.3} F1 {:.3} | balanced precision {:.3} F1 {:.3} | false positive rate {:.4}",
            r.threshold, r.precision, r.recall, r.f1, r.balanced_precision, r.balanced_f1,
            r.false_positive_rate
        );
    }
}

fn print_scores(label: &str, s: &BinaryScores) {
    println!(
        "{label}: precision {:.4}  recall {:.4}  F1 {:.4}  (tp {} fp {} fn {} tn {}); \
         balanced (negatives weighted to the positives' count): precision {:.4}  F1 {:.4}",
        s.precision, s.recall, s.f1, s.tp, s.fp, s.fn_, s.tn, s.balanced_precision, s.balanced_f1
    );
}

fn print_fit_steps(steps: &[FitStep]) {
    for s in steps {
        match s {
            FitStep::Forest {
                trees,
                nodes,
                seconds,
            } => eprintln!("trained {trees} trees ({nodes} nodes) in {seconds:.1} s"),
            FitStep::Boost { stumps, seconds } => {
                eprintln!("trained {stumps} boosted stumps in {seconds:.1} s")
            }
            FitStep::HardNegatives { reweighted, weight } => eprintln!(
                "hard-negative mining: {reweighted} training negatives reweighted x{weight}"
            ),
        }
    }
}

fn train(a: TrainArgs) -> Result<()> {
    let cfg = LegDetectorConfig::default();
    // The detector's classifier is not used for describing; any model will do.
    let det = LegDetector::with_default_model(cfg);
    let mut st = LoadStats::default();
    let vs = variants(&a)?;
    let mut samples = load_samples(&a.data, &det, &vs, &mut st)?;
    samples.extend(sim_samples(&a.sim, a.sim_seconds, &det, &vs)?);
    samples.retain(|s| s.f.0[13] <= a.data.max_range);
    for name in &a.drop_features {
        let Some(i) = idtrack_track::FEATURE_NAMES.iter().position(|n| n == name) else {
            bail!(
                "--drop-features: unknown feature `{name}` (known: {:?})",
                idtrack_track::FEATURE_NAMES
            );
        };
        for s in samples.iter_mut() {
            s.f.0[i] = 0.0;
        }
    }
    let train: Vec<&Sample> = samples.iter().filter(|s| !s.test).collect();
    let test: Vec<&Sample> = samples.iter().filter(|s| s.test && s.native).collect();
    let tr_set = Design::of(&train, a.sim_weight);
    let te_set = Design::of(&test, a.sim_weight);
    let npos = tr_set.positives();
    let tpos = te_set.positives();
    eprintln!(
        "positive bags: {} scans, {} listed legs, {} matched a segment within {} m ({} not within 1 mm)",
        st.pos_scans, st.pos_listed, st.pos_matched, a.data.match_radius, st.pos_inexact
    );
    eprintln!(
        "training: {npos} legs, {} non-legs; test: {tpos} legs, {} non-legs",
        tr_set.y.len() - npos,
        te_set.y.len() - tpos
    );
    let params = ForestParams {
        n_trees: a.trees,
        max_depth: a.max_depth,
        min_samples_leaf: a.min_leaf,
        max_features: a.max_features,
        seed: a.seed,
        balance_classes: !a.no_balance,
        ..Default::default()
    };
    let boost_params = idtrack_track::BoostParams {
        rounds: a.rounds,
        balance_classes: !a.no_balance,
        ..Default::default()
    };
    if a.data.cv && a.data.pos_split == "bag" {
        bail!("--cv splits by time blocks; it cannot be combined with --pos-split bag");
    }
    let fit_cfg = FitConfig {
        kind: match a.classifier.as_str() {
            "forest" => ClassifierKind::Forest,
            "adaboost" => ClassifierKind::AdaBoost,
            o => bail!("--classifier: expected `forest` or `adaboost`, got `{o}`"),
        },
        forest: params,
        boost: boost_params,
        hard_negative_weight: a.hard_negative_weight,
        threshold: a.data.threshold,
    };
    if a.data.cv {
        print_cross_validation(&a, &samples, &fit_cfg);
    }
    let (mut model, steps) = fit(&fit_cfg, &tr_set.x, &tr_set.y, &tr_set.w);
    print_fit_steps(&steps);
    let clf = model.classifier();
    let tr = BinaryScores::compute(clf, &tr_set.x, &tr_set.y, a.data.threshold);
    print_scores("train   ", &tr);
    let te = BinaryScores::compute(clf, &te_set.x, &te_set.y, a.data.threshold);
    print_scores("held-out", &te);
    let p: Vec<f64> = te_set.x.iter().map(|f| clf.probability(f)).collect();
    print_sweep(&p, &te_set.y);
    println!("split: {}", split_desc(&a.data));
    if let Some(p) = &a.dump {
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
        );
        writeln!(
            w,
            "label,test,source,block,native,p,{}",
            idtrack_track::FEATURE_NAMES.join(",")
        )?;
        for s in &samples {
            let f: Vec<String> = s.f.0.iter().map(|v| format!("{v:.5}")).collect();
            writeln!(
                w,
                "{},{},{},{},{},{:.4},{}",
                s.y as u8,
                s.test as u8,
                s.source,
                s.block as i64,
                s.native as u8,
                clf.probability(&s.f),
                f.join(",")
            )?;
        }
    }
    let args: Vec<String> = std::iter::once("idtrack".to_string())
        .chain(std::env::args().skip(1))
        .collect();
    let meta = idtrack_track::forest::ModelMeta {
        command: args.join(" "),
        train_positives: npos,
        train_negatives: tr_set.y.len() - npos,
        test_positives: tpos,
        test_negatives: te_set.y.len() - tpos,
        precision: te.precision,
        recall: te.recall,
        f1: te.f1,
        balanced_f1: te.balanced_f1,
        split: split_desc(&a.data),
        params: Some(params),
        jump_distance: cfg.segment.jump_distance,
        min_points: cfg.segment.min_points,
    };
    model
        .save_with_meta(meta, &a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// `legs train --cv`: pooled held-out scores over `test_every` folds of time blocks.
fn print_cross_validation(a: &TrainArgs, samples: &[Sample], fit_cfg: &FitConfig) {
    let k = a.data.test_every.max(2);
    let cv = cross_validate(samples, fit_cfg, k, a.data.cv_train_only, a.sim_weight);
    for (fold, s) in cv.folds.iter().enumerate() {
        print_scores(&format!("cv fold {fold}"), s);
    }
    let s = BinaryScores::from_probabilities(&cv.probabilities, &cv.labels, a.data.threshold);
    let what = if a.data.cv_train_only {
        " (training blocks only)"
    } else {
        ""
    };
    print_scores(&format!("cv {}-fold pooled{what}", cv.folds.len()), &s);
    print_sweep(&cv.probabilities, &cv.labels);
}

fn eval(a: EvalArgs) -> Result<()> {
    let forest = load_model(&a.model)?;
    let det = LegDetector::with_default_model(LegDetectorConfig::default());
    let mut st = LoadStats::default();
    let samples = load_samples(&a.data, &det, &[Variant::NATIVE], &mut st)?;
    let test: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.test && s.f.0[13] <= a.data.max_range)
        .collect();
    let x: Vec<LegFeatures> = test.iter().map(|s| s.f).collect();
    let y: Vec<bool> = test.iter().map(|s| s.y).collect();
    print_scores(
        "held-out",
        &BinaryScores::compute(forest.as_ref(), &x, &y, a.data.threshold),
    );
    // The same held-out scans at half the angular resolution.
    println!("split: {}", split_desc(&a.data));
    Ok(())
}

fn inspect(a: InspectArgs) -> Result<()> {
    let forest = load_model(&a.model)?;
    let det = LegDetector::new(LegDetectorConfig::default(), forest.clone());
    let bag = Bag::open(&a.bag).with_context(|| a.bag.display().to_string())?;
    for t in bag.topics() {
        println!("topic {} {} x{}", t.topic, t.msg_type, t.count);
    }
    for (i, m) in bag.scans(&a.scan_topic)?.enumerate() {
        let s = m?.value;
        if i % a.every.max(1) != 0 {
            continue;
        }
        let (seg, feats) = det.describe(&s, "inspect")?;
        println!(
            "scan {i} stamp {} beams {} angle_min {:.4} inc {:.5} ({:.3} deg) range [{}, {}] dropped {:?} segments {}",
            s.stamp, s.ranges.len(), s.angle_min, s.angle_increment,
            (s.angle_increment as f64).to_degrees(), s.range_min, s.range_max, seg.dropped, seg.segments.len()
        );
        for (g, f) in seg.segments.iter().zip(&feats) {
            let c = g.centroid();
            println!(
                "  seg beams {}..{} n {} at ({:.2},{:.2}) width {:.3} p_leg {:.2}",
                g.beams[0],
                g.beams[g.len() - 1],
                g.len(),
                c.x,
                c.y,
                f.0[3],
                forest.probability(f)
            );
        }
    }
    Ok(())
}
