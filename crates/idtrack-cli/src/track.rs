//! `idtrack legs train|eval` (leg classifier from the leg_tracker bags) and `idtrack track-bag`
//! (the anonymous person tracker over a recorded bag, CSV and a top-down PNG).
use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use idtrack_core::{LaserScan, SensorMessage, SensorMount, Stamp, Track};
use idtrack_io::{Bag, StreamKind, StreamSpec};
use idtrack_track::{
    BinaryScores, ForestParams, LegDetector, LegDetectorConfig, LegFeatures, PersonTracker,
    RandomForest, TrackerConfig,
};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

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
    #[arg(long, default_value_t = 10.0)]
    pub block_secs: f64,
    /// ... and every N-th block is held out for testing.
    #[arg(long, default_value_t = 5)]
    pub test_every: u64,
    /// A segment is a positive when its centroid is this close to a `/leg_cluster_positions` entry
    /// (leg_tracker's positions are centroids of the same clustering, so matches are near-exact).
    #[arg(long, default_value_t = 0.1)]
    pub match_radius: f64,
    /// Only segments within this range (metres) are used, as the leg detector ignores the rest.
    #[arg(long, default_value_t = LegDetectorConfig::default().max_range)]
    pub max_range: f64,
    /// Decision threshold on the forest's leg probability (default: the one the tracker uses).
    #[arg(long, default_value_t = LegDetectorConfig::default().min_confidence)]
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
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub range_noise: Vec<f64>,
    /// Features to leave out (comma separated names; they are zeroed so no tree can split on them).
    #[arg(long, value_delimiter = ',')]
    pub drop_features: Vec<String>,
    /// Hard-negative mining: after a first fit, training negatives the model calls legs
    /// (p >= threshold) get this much more weight and the model is fitted again (1: off).
    #[arg(long, default_value_t = 1.0)]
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
    #[arg(long, default_value_t = 60.0)]
    pub sim_seconds: f64,
    /// Weight of each simulated sample relative to a real one.
    #[arg(long, default_value_t = 1.0)]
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

#[derive(Args)]
pub struct TrackBagArgs {
    /// A ROS1 bag or an MCAP file (told apart by their magic bytes). MCAP: any file whose scan
    /// topic holds `sensor_msgs/LaserScan` (ros1) or `sensor_msgs/msg/LaserScan` (cdr, rosbag2);
    /// an idtrack run (`idtrack sim --record`) also gives odometry and depth frames.
    pub bag: PathBuf,
    /// The `sensor_msgs/LaserScan` topic.
    #[arg(long, default_value = "/scan")]
    pub scan_topic: String,
    /// Optional depth image topic (`sensor_msgs/Image`, 16UC1 mm or 32FC1 m) for the upper-body detector.
    #[arg(long)]
    pub camera: Option<String>,
    /// Camera info topic for `--camera` (default: `<camera's parent>/camera_info`).
    #[arg(long)]
    pub camera_info: Option<String>,
    /// Camera mount in the base frame: x,y,z,yaw,pitch (metres, radians; pitch > 0 looks down).
    #[arg(long, value_delimiter = ',', default_value = "0,0,1.2,0,0")]
    pub camera_mount: Vec<f64>,
    /// Laser mount in the base frame: x,y,yaw (metres, radians). The odometry of an idtrack run
    /// is the base's, so give the mount for a moving robot (the simulator's is 0.12,0,0). Output
    /// is in the laser frame either way.
    #[arg(long, value_delimiter = ',', default_value = "0,0,0")]
    pub laser_mount: Vec<f64>,
    /// Ignore the odometry of an idtrack run (tracks then assume a robot that does not move).
    #[arg(long)]
    pub no_odom: bool,
    /// Leg model file (default: the built-in model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Tracker configuration (JSON of `TrackerConfig`; missing fields take the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The tracker's association: `hungarian` (global nearest neighbour, the default of every
    /// command) or `greedy`.
    #[arg(long)]
    pub association: Option<String>,
    /// Output CSV: `stamp_ns,scan_index,track_id,x,y,z,occluded`, x and y in the laser frame.
    #[arg(long)]
    pub out: PathBuf,
    /// Also draw a top-down picture of the tracks over the scans.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// The scan the picture shows (default: the first scan with the most confirmed tracks).
    #[arg(long)]
    pub png_scan: Option<usize>,
    /// Seconds of track history drawn as trails behind each track.
    #[arg(long, default_value_t = 8.0)]
    pub png_trail: f64,
}

pub fn legs(c: LegsCommand) -> Result<()> {
    match c {
        LegsCommand::Train(a) => train(a),
        LegsCommand::Eval(a) => eval(a),
        LegsCommand::Inspect(a) => inspect(a),
    }
}

struct Sample {
    f: LegFeatures,
    y: bool,
    test: bool,
    /// 0 real (leg_tracker bags), 1 simulated.
    source: u8,
    /// Time block in its bag (`u64::MAX`: always training, e.g. simulated samples).
    block: u64,
    /// At the sensor's own resolution (not a decimated copy).
    native: bool,
}

/// One augmented copy of the training scans: every `k`-th beam, then range noise of
/// `noise * range` (standard deviation). `(1, 0.0)` is the scan as recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Variant {
    k: usize,
    noise: f64,
}

impl Variant {
    const NATIVE: Variant = Variant { k: 1, noise: 0.0 };
    fn native(&self) -> bool {
        *self == Self::NATIVE
    }
    /// The variant of `scan`; the noise seed is taken from the scan's stamp, the decimation and
    /// `salt` (which bag or topic), so retraining reproduces the same samples.
    fn apply(&self, scan: &LaserScan, salt: u64) -> LaserScan {
        let s = idtrack_track::augment::decimate(scan, self.k);
        if self.noise > 0.0 {
            let seed = (scan.stamp.nanos() as u64)
                ^ salt.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ ((self.k as u64) << 56)
                ^ self.noise.to_bits();
            idtrack_track::augment::add_range_noise(&s, self.noise, seed)
        } else {
            s
        }
    }
}

/// A stable number for a bag or topic name (FNV-1a), to seed its noise.
fn bag_salt(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Every combination of `--decimate` and `--range-noise`.
fn variants(a: &TrainArgs) -> Result<Vec<Variant>> {
    if let Some(n) = a
        .range_noise
        .iter()
        .find(|n| !(n.is_finite() && **n >= 0.0 && **n < 0.2))
    {
        bail!("--range-noise: expected fractions of the range in [0, 0.2), got {n}");
    }
    if a.decimate.contains(&0) {
        bail!("--decimate: factors must be >= 1");
    }
    let mut v = Vec::new();
    for &k in &a.decimate {
        for &noise in &a.range_noise {
            v.push(Variant { k, noise });
        }
    }
    if v.is_empty() {
        bail!("--decimate and --range-noise must each list at least one value");
    }
    Ok(v)
}

#[derive(Default)]
struct LoadStats {
    pos_scans: usize,
    pos_listed: usize,
    pos_matched: usize,
    /// Matched legs whose segment centroid is not the listed position (> 1 mm): our segmentation
    /// cut that leg differently from leg_tracker's.
    pos_inexact: usize,
    neg_scans: usize,
}

fn load_samples(
    d: &DataArgs,
    det: &LegDetector,
    variants: &[Variant],
    stats: &mut LoadStats,
) -> Result<Vec<Sample>> {
    let dir = &d.data;
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| {
            format!(
                "--data {}: cannot read the leg_tracker bags (they are in the repository's \
                 data/leg_tracker: run from a clone of idtrack, or give --data DIR)",
                dir.display()
            )
        })?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.ends_with(".bag"))
        .collect();
    names.sort();
    let pos: Vec<&String> = names
        .iter()
        .filter(|n| n.starts_with("positive_") && n.ends_with("_extracted.bag"))
        .collect();
    let neg: Vec<&String> = names
        .iter()
        .filter(|n| n.starts_with("negative_"))
        .collect();
    if pos.is_empty() || neg.is_empty() {
        bail!(
            "{}: need positive_*_extracted.bag and negative_*.bag files",
            dir.display()
        );
    }
    let by_bag = match d.pos_split.as_str() {
        "bag" => true,
        "blocks" => false,
        o => bail!("--pos-split: expected `bag` or `blocks`, got `{o}`"),
    };
    for t in d.test_pos.iter().filter(|_| by_bag) {
        if !pos.contains(&t) {
            bail!("--test-pos {t}: no such positive bag in {}", dir.display());
        }
    }
    let mut out = Vec::new();
    for name in pos {
        let path = dir.join(name);
        let src = path.display().to_string();
        let bag_test = by_bag && d.test_pos.iter().any(|t| t == name);
        let scans = idtrack_io::read_laser_scans(&path, "/training_scan")
            .with_context(|| format!("{src}: /training_scan"))?;
        let marks = idtrack_io::read_pose_arrays(&path, "/leg_cluster_positions")
            .with_context(|| format!("{src}: /leg_cluster_positions"))?;
        if scans.len() != marks.len() {
            eprintln!(
                "warning: {src}: {} scans but {} position messages; pairing the first {}",
                scans.len(),
                marks.len(),
                scans.len().min(marks.len())
            );
        }
        let mut n = 0;
        let t0 = scans.first().map(|s| s.stamp).unwrap_or_default();
        let mut ntest = 0;
        for (scan, (_, legs)) in scans.iter().zip(&marks) {
            stats.pos_scans += 1;
            let secs = scan.stamp.secs_since(t0);
            let test = bag_test || (!by_bag && is_test_block(d, secs));
            let block = block_of(d, secs);
            // Held-out data is scored at the sensor's own resolution only (cross-validation
            // needs every block at every resolution: each is training data in other folds).
            let vs: &[Variant] = if test && !d.cv {
                &[Variant::NATIVE]
            } else {
                variants
            };
            for v in vs {
                let s = v.apply(scan, bag_salt(name));
                let (seg, feats) = det.describe(&s, &src)?;
                let cents: Vec<_> = seg.segments.iter().map(|s| s.centroid()).collect();
                for &(lx, ly, _) in legs {
                    if v.native() {
                        stats.pos_listed += 1;
                    }
                    let best = cents
                        .iter()
                        .enumerate()
                        .map(|(i, c)| (i, (c.x - lx).hypot(c.y - ly)))
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    if let Some((i, dist)) = best {
                        if dist <= d.match_radius {
                            if v.native() {
                                stats.pos_matched += 1;
                                stats.pos_inexact += (dist > 1e-3) as usize;
                            }
                            out.push(Sample {
                                f: feats[i],
                                y: true,
                                test,
                                source: 0,
                                block,
                                native: v.native(),
                            });
                            n += 1;
                            ntest += test as usize;
                        }
                    }
                }
            }
        }
        eprintln!(
            "{name}: {} scans, {n} leg segments ({ntest} test)",
            scans.len()
        );
    }
    for name in neg {
        let path = dir.join(name);
        let src = path.display().to_string();
        let bag = Bag::open(&path).with_context(|| src.clone())?;
        let topics: Vec<String> = bag
            .topics()
            .into_iter()
            .filter(|t| t.msg_type == "sensor_msgs/LaserScan")
            .map(|t| t.topic)
            .collect();
        let mut t0: Option<Stamp> = None;
        let (mut ntrain, mut ntest) = (0, 0);
        for topic in &topics {
            for m in bag
                .scans(topic)
                .with_context(|| format!("{src}: {topic}"))?
            {
                let scan = m.with_context(|| format!("{src}: {topic}"))?.value;
                stats.neg_scans += 1;
                let t0 = *t0.get_or_insert(scan.stamp);
                let secs = scan.stamp.secs_since(t0);
                let test = is_test_block(d, secs);
                let block = block_of(d, secs);
                let vs: &[Variant] = if test && !d.cv {
                    &[Variant::NATIVE]
                } else {
                    variants
                };
                for v in vs {
                    let s = v.apply(&scan, bag_salt(name) ^ bag_salt(topic));
                    let (_, feats) = det.describe(&s, &format!("{src}:{topic}"))?;
                    for f in feats {
                        if test {
                            ntest += 1
                        } else {
                            ntrain += 1
                        }
                        out.push(Sample {
                            f,
                            y: false,
                            test,
                            source: 0,
                            block,
                            native: v.native(),
                        });
                    }
                }
            }
        }
        eprintln!(
            "{name}: topics {topics:?}, {ntrain} training and {ntest} test segments (all negative)"
        );
    }
    Ok(out)
}

/// Labelled segments from simulated scans: a segment is a leg when its centroid is within 0.12 m of
/// a leg centre (a leg's front arc is a leg radius, 0.06 m, from its centre) or of the midpoint of
/// two legs less than 0.3 m apart (both legs in one segment); it is clutter when it is more than
/// 0.5 m from every leg; anything between is ambiguous and left out.
fn sim_samples(
    names: &[String],
    seconds: f64,
    det: &LegDetector,
    variants: &[Variant],
) -> Result<Vec<Sample>> {
    use idtrack_core::SensorMessage;
    let mut out = Vec::new();
    for name in names {
        let mut sc = idtrack_sim::Scenario::load(name)?;
        sc.camera.enabled = false;
        let mut sim = idtrack_sim::Simulator::new(&sc, 7)?;
        let mut ctrl = idtrack_sim::GroundTruthController::for_scenario(&sc);
        let (mut npos, mut nneg) = (0, 0);
        while !sim.is_done() && sim.time() < seconds {
            let msgs = sim.step(&mut ctrl);
            if !msgs.iter().any(|m| matches!(m, SensorMessage::Scan(_))) {
                continue;
            }
            let Some((scan, pose)) = sim.last_scan() else {
                continue;
            };
            let legs: Vec<[f64; 2]> = sim.people().iter().flat_map(|p| p.legs()).collect();
            let mids: Vec<[f64; 2]> = sim
                .people()
                .iter()
                .map(|p| p.legs())
                .filter(|l| (l[0][0] - l[1][0]).hypot(l[0][1] - l[1][1]) < 0.3)
                .map(|l| [(l[0][0] + l[1][0]) / 2.0, (l[0][1] + l[1][1]) / 2.0])
                .collect();
            for v in variants {
                let s = v.apply(scan, bag_salt(name));
                let (seg, feats) = det.describe(&s, name)?;
                for (g, f) in seg.segments.iter().zip(feats) {
                    let w = pose.transform_point(g.centroid());
                    let d = |v: &[[f64; 2]]| {
                        v.iter()
                            .map(|q| (q[0] - w.x).hypot(q[1] - w.y))
                            .fold(f64::INFINITY, f64::min)
                    };
                    let (dl, dm) = (d(&legs), d(&mids));
                    let y = if dl < 0.12 || dm < 0.12 {
                        true
                    } else if dl > 0.5 {
                        false
                    } else {
                        continue;
                    };
                    if y {
                        npos += 1
                    } else {
                        nneg += 1
                    }
                    out.push(Sample {
                        f,
                        y,
                        test: false,
                        source: 1,
                        block: u64::MAX,
                        native: v.native(),
                    });
                }
            }
        }
        eprintln!("sim {name}: {npos} leg and {nneg} clutter segments (training only)");
    }
    Ok(out)
}

/// Index of the time block of `block_secs` (from the start of its bag) holding `secs`.
fn block_of(d: &DataArgs, secs: f64) -> u64 {
    (secs.max(0.0) / d.block_secs) as u64
}

/// Time blocks of `block_secs` from the start of each bag; every `test_every`-th is held out.
fn is_test_block(d: &DataArgs, secs: f64) -> bool {
    d.test_every > 0 && block_of(d, secs) % d.test_every == d.test_every - 1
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
fn print_sweep(clf: &dyn idtrack_track::LegClassifier, x: &[LegFeatures], y: &[bool]) {
    let p: Vec<f64> = x.iter().map(|f| clf.probability(f)).collect();
    print_sweep_p(&p, y);
}

fn print_sweep_p(p: &[f64], y: &[bool]) {
    let npos = y.iter().filter(|&&l| l).count().max(1) as f64;
    let nneg = (y.len() as f64 - npos).max(1.0);
    for th in [0.3, 0.4, 0.5, 0.6, 0.7, 0.8] {
        let tp = p.iter().zip(y).filter(|(p, &l)| l && **p >= th).count() as f64;
        let fp = p.iter().zip(y).filter(|(p, &l)| !l && **p >= th).count() as f64;
        let r = tp / npos;
        let pr = tp / (tp + fp).max(1.0);
        let fpb = fp * npos / nneg;
        let prb = tp / (tp + fpb).max(1e-9);
        eprintln!(
            "  threshold {th:.1}: precision {pr:.3} recall {r:.3} F1 {:.3} | balanced precision {prb:.3} F1 {:.3} | false positive rate {:.4}",
            2.0 * pr * r / (pr + r).max(1e-9),
            2.0 * prb * r / (prb + r).max(1e-9),
            fp / nneg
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
    let xtr: Vec<LegFeatures> = train.iter().map(|s| s.f).collect();
    let ytr: Vec<bool> = train.iter().map(|s| s.y).collect();
    let wtr: Vec<f64> = train
        .iter()
        .map(|s| if s.source == 1 { a.sim_weight } else { 1.0 })
        .collect();
    let xte: Vec<LegFeatures> = test.iter().map(|s| s.f).collect();
    let yte: Vec<bool> = test.iter().map(|s| s.y).collect();
    let npos = ytr.iter().filter(|&&y| y).count();
    let tpos = yte.iter().filter(|&&y| y).count();
    eprintln!(
        "positive bags: {} scans, {} listed legs, {} matched a segment within {} m ({} not within 1 mm)",
        st.pos_scans, st.pos_listed, st.pos_matched, a.data.match_radius, st.pos_inexact
    );
    eprintln!(
        "training: {npos} legs, {} non-legs; test: {tpos} legs, {} non-legs",
        ytr.len() - npos,
        yte.len() - tpos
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
    if a.data.cv {
        cross_validate(&a, &samples, &params, &boost_params)?;
    }
    let mut model = fit(&a, &params, &boost_params, &xtr, &ytr, &wtr, true)?;
    let clf = model.classifier();
    let tr = BinaryScores::compute(clf, &xtr, &ytr, a.data.threshold);
    print_scores("train   ", &tr);
    let te = BinaryScores::compute(clf, &xte, &yte, a.data.threshold);
    print_scores("held-out", &te);
    print_sweep(clf, &xte, &yte);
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
        train_negatives: ytr.len() - npos,
        test_positives: tpos,
        test_negatives: yte.len() - tpos,
        precision: te.precision,
        recall: te.recall,
        f1: te.f1,
        balanced_f1: te.balanced_f1,
        split: split_desc(&a.data),
        params: Some(params),
        jump_distance: cfg.segment.jump_distance,
        min_points: cfg.segment.min_points,
    };
    match &mut model {
        Model::Forest(f) => {
            f.meta = meta;
            f.save(&a.out)
        }
        Model::Boost(b) => {
            b.meta = meta;
            b.meta.params = None;
            b.save(&a.out)
        }
    }
    .with_context(|| format!("writing {}", a.out.display()))?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// Trains the classifier `--classifier` names (twice with `--hard-negative-weight`).
fn fit(
    a: &TrainArgs,
    params: &ForestParams,
    boost_params: &idtrack_track::BoostParams,
    x: &[LegFeatures],
    y: &[bool],
    w: &[f64],
    verbose: bool,
) -> Result<Model> {
    let first = fit_once(a, params, boost_params, x, y, w, verbose)?;
    if a.hard_negative_weight == 1.0 {
        return Ok(first);
    }
    let clf = first.classifier();
    let mut hard = 0;
    let w2: Vec<f64> = (0..x.len())
        .map(|i| {
            let wi = w.get(i).copied().unwrap_or(1.0);
            if !y[i] && clf.probability(&x[i]) >= a.data.threshold {
                hard += 1;
                wi * a.hard_negative_weight
            } else {
                wi
            }
        })
        .collect();
    if verbose {
        eprintln!(
            "hard-negative mining: {hard} training negatives reweighted x{}",
            a.hard_negative_weight
        );
    }
    fit_once(a, params, boost_params, x, y, &w2, verbose)
}

fn fit_once(
    a: &TrainArgs,
    params: &ForestParams,
    boost_params: &idtrack_track::BoostParams,
    x: &[LegFeatures],
    y: &[bool],
    w: &[f64],
    verbose: bool,
) -> Result<Model> {
    let t = std::time::Instant::now();
    Ok(match a.classifier.as_str() {
        "forest" => {
            let f = RandomForest::train_weighted(x, y, w, params);
            if verbose {
                eprintln!(
                    "trained {} trees ({} nodes) in {:.1} s",
                    f.n_trees(),
                    f.n_nodes(),
                    t.elapsed().as_secs_f64()
                );
            }
            Model::Forest(f)
        }
        "adaboost" => {
            let b = idtrack_track::BoostedStumps::train(x, y, w, boost_params);
            if verbose {
                eprintln!(
                    "trained {} boosted stumps in {:.1} s",
                    b.n_stumps(),
                    t.elapsed().as_secs_f64()
                );
            }
            Model::Boost(b)
        }
        o => bail!("--classifier: expected `forest` or `adaboost`, got `{o}`"),
    })
}

/// `legs train --cv`: pooled held-out scores over `test_every` folds of time blocks.
fn cross_validate(
    a: &TrainArgs,
    samples: &[Sample],
    params: &ForestParams,
    boost_params: &idtrack_track::BoostParams,
) -> Result<()> {
    if a.data.pos_split == "bag" {
        bail!("--cv splits by time blocks; it cannot be combined with --pos-split bag");
    }
    let k = a.data.test_every.max(2);
    let (mut p, mut y) = (Vec::new(), Vec::new());
    // The test blocks are those with `block % k == k - 1` (`is_test_block`).
    let folds = if a.data.cv_train_only { k - 1 } else { k };
    let usable = |s: &Sample| !(a.data.cv_train_only && s.test);
    for fold in 0..folds {
        let held = |s: &Sample| s.block != u64::MAX && s.block % k == fold;
        let tr: Vec<&Sample> = samples.iter().filter(|s| usable(s) && !held(s)).collect();
        let te: Vec<&Sample> = samples
            .iter()
            .filter(|s| usable(s) && held(s) && s.native)
            .collect();
        let xtr: Vec<LegFeatures> = tr.iter().map(|s| s.f).collect();
        let ytr: Vec<bool> = tr.iter().map(|s| s.y).collect();
        let wtr: Vec<f64> = tr
            .iter()
            .map(|s| if s.source == 1 { a.sim_weight } else { 1.0 })
            .collect();
        let m = fit(a, params, boost_params, &xtr, &ytr, &wtr, false)?;
        let clf = m.classifier();
        let xte: Vec<LegFeatures> = te.iter().map(|s| s.f).collect();
        let yte: Vec<bool> = te.iter().map(|s| s.y).collect();
        let s = BinaryScores::compute(clf, &xte, &yte, a.data.threshold);
        print_scores(&format!("cv fold {fold}"), &s);
        p.extend(xte.iter().map(|f| clf.probability(f)));
        y.extend(yte);
    }
    let s = BinaryScores::from_probabilities(&p, &y, a.data.threshold);
    let what = if a.data.cv_train_only {
        " (training blocks only)"
    } else {
        ""
    };
    print_scores(&format!("cv {folds}-fold pooled{what}"), &s);
    print_sweep_p(&p, &y);
    Ok(())
}

/// A `TrackerConfig` from JSON, or the runtime's tracker (Hungarian association, the same for
/// every entry point). Fields the file leaves out take the runtime's values.
fn read_config(p: &Option<PathBuf>) -> Result<TrackerConfig> {
    let base = idtrack_pipeline::config::default_tracker();
    let Some(p) = p else { return Ok(base) };
    let s = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    let user: serde_json::Value =
        serde_json::from_str(&s).with_context(|| format!("{}: not JSON", p.display()))?;
    let mut merged = serde_json::to_value(base)?;
    overlay(&mut merged, user);
    serde_json::from_value::<TrackerConfig>(merged)
        .with_context(|| format!("{}: not a TrackerConfig", p.display()))
}

/// `over`'s fields written into `base`, objects merged field by field.
fn overlay(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => overlay(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// A trained leg model of either kind.
enum Model {
    Forest(RandomForest),
    Boost(idtrack_track::BoostedStumps),
}

impl Model {
    fn classifier(&self) -> &dyn idtrack_track::LegClassifier {
        match self {
            Model::Forest(f) => f,
            Model::Boost(b) => b,
        }
    }
}

/// A model file (random forest or AdaBoost), or the built-in forest.
fn load_model(p: &Option<PathBuf>) -> Result<Arc<dyn idtrack_track::LegClassifier>> {
    Ok(match p {
        Some(p) => idtrack_track::load_classifier(p)?,
        None => Arc::new(RandomForest::default_model()),
    })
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

pub(crate) fn mount_from(v: &[f64], what: &str) -> Result<SensorMount> {
    if v.len() != 5 || v.iter().any(|x| !x.is_finite()) {
        bail!("{what}: expected 5 finite numbers x,y,z,yaw,pitch, got {v:?}");
    }
    Ok(SensorMount {
        x: v[0],
        y: v[1],
        z: v[2],
        yaw: v[3],
        pitch: v[4],
    })
}

/// An `--association` value.
pub(crate) fn association(m: &str) -> Result<idtrack_track::AssociationMethod> {
    Ok(match m {
        "hungarian" => idtrack_track::AssociationMethod::Hungarian,
        "greedy" => idtrack_track::AssociationMethod::Greedy,
        _ => bail!("--association: expected hungarian or greedy, got {m:?}"),
    })
}

/// A scan or depth frame of track-bag, held until the odometry just after it has been read.
enum Held {
    Depth(idtrack_core::DepthImage),
    Scan(LaserScan),
}

impl Held {
    fn stamp(&self) -> Stamp {
        match self {
            Held::Depth(d) => d.stamp,
            Held::Scan(s) => s.stamp,
        }
    }
}

pub fn track_bag(a: TrackBagArgs) -> Result<()> {
    let src = a.bag.display().to_string();
    idtrack_io::file_kind(&a.bag).with_context(|| format!("opening {src}"))?;
    let topics = idtrack_io::list_topics_any(&a.bag).with_context(|| format!("opening {src}"))?;
    if !topics.iter().any(|t| t.topic == a.scan_topic) {
        let list: Vec<String> = topics
            .iter()
            .map(|t| format!("{} ({}, {})", t.topic, t.msg_type, t.count))
            .collect();
        bail!(
            "{src}: no topic {} (topics: {})",
            a.scan_topic,
            list.join(", ")
        );
    }
    let mut cfg = read_config(&a.config)?;
    if let Some(m) = &a.association {
        cfg.association.method = association(m)?;
    }
    let forest = load_model(&a.model)?;
    let mut tracker = PersonTracker::with_classifier(cfg, forest)?;
    let lm = &a.laser_mount;
    if lm.len() != 3 || lm.iter().any(|x| !x.is_finite()) {
        bail!("--laser-mount: expected 3 finite numbers x,y,yaw, got {lm:?}");
    }
    let laser_mount = SensorMount {
        x: lm[0],
        y: lm[1],
        z: 0.0,
        yaw: lm[2],
        pitch: 0.0,
    };
    let camera_mount = mount_from(&a.camera_mount, "--camera-mount")?;

    // The scans, with depth frames and camera info when `--camera` is given, and the odometry of
    // an idtrack run, in stamp order (one reader for bags and MCAP files).
    let mut specs = Vec::new();
    if let Some(cam) = &a.camera {
        let info_topic = a.camera_info.clone().unwrap_or_else(|| {
            let parent = cam.rsplit_once('/').map(|(p, _)| p).unwrap_or("");
            format!("{parent}/camera_info")
        });
        specs.push(StreamSpec::required(StreamKind::CameraInfo, &info_topic));
        // Before the scans: a depth frame of a scan's stamp is fused with that scan.
        specs.push(StreamSpec::required(StreamKind::Depth, cam));
    }
    specs.push(StreamSpec::required(StreamKind::Scan, &a.scan_topic));
    let mut camera_info = None;
    let mut odom = idtrack_track::OdomBuffer::default();
    let mut use_odom = false;

    let mut out = std::io::BufWriter::new(
        std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?,
    );
    writeln!(out, "stamp_ns,scan_index,track_id,x,y,z,occluded")?;
    let mut history: Vec<(usize, Track)> = Vec::new();
    let mut scans_for_png: Vec<(usize, LaserScan)> = Vec::new();
    let mut n_scans = 0usize;
    let mut idx = 0usize;
    let mut bad_scans = 0usize;
    let mut depth_errors = 0usize;
    let t_start = std::time::Instant::now();
    // Scans and depth frames wait until the odometry up to 0.1 s after them is in (to
    // interpolate the pose at their stamp); of one stamp, depth frames go first.
    let mut held: Vec<Held> = Vec::new();
    let lookahead = |use_odom: bool| if use_odom { 0.1 } else { 0.0 };
    let mut release = |held: &mut Vec<Held>,
                       until: Option<Stamp>,
                       odom: &idtrack_track::OdomBuffer,
                       camera_info: &Option<idtrack_core::CameraInfo>|
     -> Result<()> {
        held.sort_by_key(|h| (h.stamp(), matches!(h, Held::Scan(_))));
        let n = held
            .iter()
            .take_while(|h| until.is_none_or(|u| h.stamp() < u))
            .count();
        for h in held.drain(..n) {
            match h {
                Held::Depth(d) => {
                    let Some(info) = camera_info.as_ref() else {
                        depth_errors += 1;
                        continue;
                    };
                    if let Err(e) = tracker.add_depth(&d, info, &camera_mount, odom.at(d.stamp)) {
                        depth_errors += 1;
                        if depth_errors <= 3 {
                            eprintln!("warning: {src}: depth frame skipped: {e}");
                        }
                    }
                }
                Held::Scan(scan) => {
                    let i = idx;
                    idx += 1;
                    let tracks =
                        match tracker.process_scan(&scan, &laser_mount, odom.at(scan.stamp)) {
                            Ok(t) => t,
                            Err(e) => {
                                bad_scans += 1;
                                if bad_scans <= 3 {
                                    eprintln!("warning: {src}: scan {i} skipped: {e}");
                                }
                                continue;
                            }
                        };
                    n_scans += 1;
                    for t in &tracks {
                        let p = idtrack_track::legs::base_to_laser(&laser_mount, t.x, t.y);
                        writeln!(
                            out,
                            "{},{},{},{:.4},{:.4},{:.4},{}",
                            scan.stamp.nanos(),
                            i,
                            t.id,
                            p.x,
                            p.y,
                            t.z,
                            t.is_occluded as u8
                        )?;
                        history.push((i, t.clone()));
                    }
                    if a.png.is_some() {
                        scans_for_png.push((i, scan));
                    }
                }
            }
        }
        Ok(())
    };
    let read = idtrack_io::for_each_message(&a.bag, &specs, |m| -> Result<()> {
        let stamp = m.stamp();
        match m {
            SensorMessage::Robot(r) if !a.no_odom => {
                if !use_odom {
                    use_odom = true;
                    eprintln!("{src}: an idtrack run: using its odometry (--no-odom to ignore it)");
                }
                odom.push(r.stamp, r.odom);
            }
            SensorMessage::CameraInfo { info, .. } if a.camera.is_some() => {
                camera_info = Some(info)
            }
            SensorMessage::Depth(d) if a.camera.is_some() => held.push(Held::Depth(d)),
            SensorMessage::Scan(s) => held.push(Held::Scan(s)),
            _ => return Ok(()),
        }
        let until = stamp + (-lookahead(use_odom));
        release(&mut held, Some(until), &odom, &camera_info)
    })
    .with_context(|| format!("reading {src}"))?;
    release(&mut held, None, &odom, &camera_info)?;
    drop(release);
    if read.idtrack_run && a.camera.is_some() && camera_info.is_none() {
        eprintln!("warning: {src}: no camera info: depth frames skipped");
    }
    out.flush()?;
    let st = tracker.stats();
    let ids: std::collections::BTreeSet<u64> = history.iter().map(|(_, t)| t.id).collect();
    let dt = t_start.elapsed().as_secs_f64();
    eprintln!(
        "{n_scans} scans ({bad_scans} skipped) in {dt:.2} s ({:.3} ms/scan): {} track rows, {} \
         confirmed tracks; {} legs, {} laser people, {} depth people in {} frames; {} dropped \
         beams; {} resets",
        dt * 1e3 / n_scans.max(1) as f64,
        history.len(),
        ids.len(),
        st.legs,
        st.laser_people,
        st.depth_people,
        st.depth_frames,
        st.dropped_beams,
        st.resets
    );
    println!("wrote {}", a.out.display());
    if let Some(png) = &a.png {
        let pick = match a.png_scan {
            Some(i) => i,
            None => {
                let mut count = std::collections::BTreeMap::<usize, usize>::new();
                for (i, _) in &history {
                    *count.entry(*i).or_default() += 1;
                }
                let best = count.values().copied().max().unwrap_or(0);
                count
                    .iter()
                    .find(|(_, &c)| c == best)
                    .map(|(i, _)| *i)
                    .unwrap_or(0)
            }
        };
        draw_png(png, &scans_for_png, &history, pick, a.png_trail)?;
        eprintln!("picture of scan {pick}");
        println!("wrote {}", png.display());
    }
    Ok(())
}

/// A top-down picture of one moment, laser frame, forward (x) up and left (y) left: a 1 m grid, all
/// scans faded grey (static structure shows dark), the chosen scan in black, and each track
/// confirmed at that scan as a filled dot (a ring when predicted through an occlusion) with its last
/// `trail` seconds as a line of the same colour (observed parts solid, predicted parts dotted).
fn draw_png(
    path: &Path,
    scans: &[(usize, LaserScan)],
    hist: &[(usize, Track)],
    pick: usize,
    trail: f64,
) -> Result<()> {
    let Some((_, now)) = scans.iter().find(|(i, _)| *i == pick) else {
        bail!(
            "--png-scan {pick}: no such scan (the bag has {} usable scans)",
            scans.len()
        );
    };
    let t_now = now.stamp;
    let current: Vec<&Track> = hist
        .iter()
        .filter(|(i, _)| *i == pick)
        .map(|(_, t)| t)
        .collect();
    let ids: std::collections::BTreeSet<u64> = current.iter().map(|t| t.id).collect();
    let trails: Vec<&Track> = hist
        .iter()
        .filter(|(i, t)| *i <= pick && ids.contains(&t.id) && t_now.secs_since(t.stamp) <= trail)
        .map(|(_, t)| t)
        .collect();
    // Fit the view to the chosen scan and the trails (square, 0.5 m margin).
    let pts: Vec<(f64, f64)> = now
        .points()
        .0
        .iter()
        .map(|(_, p)| (p.x, p.y))
        .chain(trails.iter().map(|t| (t.x, t.y)))
        .chain(std::iter::once((0.0, 0.0)))
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + 0.5).clamp(1.0, 30.0);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let size = 900usize;
    let scale = size as f64 / (2.0 * half);
    let mut img = vec![255u8; size * size * 3];
    let to_px = |x: f64, y: f64| -> Option<(usize, usize)> {
        let c = (size as f64 / 2.0 - (y - cy) * scale).round();
        let r = (size as f64 / 2.0 - (x - cx) * scale).round();
        (c >= 0.0 && r >= 0.0 && (c as usize) < size && (r as usize) < size)
            .then_some((c as usize, r as usize))
    };
    let put = |img: &mut Vec<u8>, c: usize, r: usize, col: [u8; 3]| {
        let i = (r * size + c) * 3;
        img[i..i + 3].copy_from_slice(&col);
    };
    let disc = |img: &mut Vec<u8>, px: (usize, usize), rad: f64, col: [u8; 3], ring: bool| {
        let ri = rad.ceil() as i64;
        for dr in -ri..=ri {
            for dc in -ri..=ri {
                let d = ((dr * dr + dc * dc) as f64).sqrt();
                if d > rad || (ring && d < rad - 2.5) {
                    continue;
                }
                let (c, r) = (px.0 as i64 + dc, px.1 as i64 + dr);
                if c >= 0 && r >= 0 && (c as usize) < size && (r as usize) < size {
                    put(img, c as usize, r as usize, col);
                }
            }
        }
    };
    // Grid every metre.
    for k in (x0 - half).floor() as i64..=(x1 + half).ceil() as i64 {
        for t in 0..size {
            let tt = (t as f64 / scale) - half;
            for (x, y) in [(k as f64, cy + tt), (cx + tt, k as f64)] {
                if let Some((c, r)) = to_px(x, y) {
                    put(&mut img, c, r, [228, 228, 228]);
                }
            }
        }
    }
    let step = (scans.len() / 300).max(1);
    for (_, s) in scans.iter().step_by(step) {
        for (_, p) in s.points().0 {
            if let Some((c, r)) = to_px(p.x, p.y) {
                let i = (r * size + c) * 3;
                for v in &mut img[i..i + 3] {
                    *v = v.saturating_sub(12);
                }
            }
        }
    }
    let palette: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 190, 190],
        [240, 50, 230],
        [128, 128, 0],
    ];
    for t in &current {
        let col = palette[(t.id as usize) % palette.len()];
        let mine: Vec<&&Track> = trails.iter().filter(|u| u.id == t.id).collect();
        for w in mine.windows(2) {
            let (a, b) = (w[0], w[1]);
            let steps = ((b.x - a.x).hypot(b.y - a.y) * scale).ceil().max(1.0) as usize;
            for i in 0..=steps {
                if b.is_occluded && i % 6 > 1 {
                    continue;
                }
                let f = i as f64 / steps as f64;
                if let Some(px) = to_px(a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f) {
                    disc(&mut img, px, 1.5, col, false);
                }
            }
        }
    }
    for (_, p) in now.points().0 {
        if let Some(px) = to_px(p.x, p.y) {
            disc(&mut img, px, 1.6, [0, 0, 0], false);
        }
    }
    for t in &current {
        let col = palette[(t.id as usize) % palette.len()];
        if let Some(px) = to_px(t.x, t.y) {
            disc(&mut img, px, 9.0, col, t.is_occluded);
        }
    }
    // The sensor: a red triangle pointing forward (up).
    if let Some((sc, sr)) = to_px(0.0, 0.0) {
        for dr in 0..14i64 {
            for dc in -(dr / 2)..=(dr / 2) {
                let (c, r) = (sc as i64 + dc, sr as i64 - 7 + dr);
                if c >= 0 && r >= 0 && (c as usize) < size && (r as usize) < size {
                    put(&mut img, c as usize, r as usize, [200, 0, 0]);
                }
            }
        }
    }
    idtrack_experiments::charts::write_png(path, size as u32, size as u32, &img)
}

#[derive(Args)]
pub struct TrackSimArgs {
    /// Scenarios (built-in names or TOML files).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "exp1,exp2,exp3,exp4,exp5"
    )]
    pub scenarios: Vec<String>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Stop each run after this many simulated seconds (default: the scenario's duration).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// CLEAR-MOT matching distance, metres.
    #[arg(long, default_value_t = 0.75)]
    pub max_dist: f64,
    /// Also write the table as Markdown here.
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Diagnostics: write every reported track of every scored frame as CSV (scenario, sensors,
    /// stamp, id, world position, distance to the nearest visible / any person and to the nearest
    /// low static object) to find where false tracks come from.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Tracker configuration (JSON of `TrackerConfig`; missing fields take the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Leg model file (default: the built-in model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Give the tracker the last odometry message as is instead of interpolating to the stamp.
    #[arg(long)]
    pub odom_latest: bool,
}

/// One tracker variant being scored: its tracker and CLEAR-MOT accumulator.
struct Scored {
    name: &'static str,
    tracker: PersonTracker,
    acc: idtrack_eval::MotAccumulator,
    pending: Option<(Stamp, Vec<Track>)>,
}

impl Scored {
    fn score(
        &mut self,
        gt: &idtrack_core::GroundTruthFrame,
        laser: bool,
        depth: bool,
        dump: &mut Option<Dump>,
    ) -> Result<()> {
        let Some((_, tracks)) = self.pending.take_if(|(s, _)| *s == gt.stamp) else {
            return Ok(());
        };
        if let Some(d) = dump.as_mut() {
            d.write(self.name, gt, &tracks, laser, depth)?;
        }
        let vis: Vec<(u64, nalgebra::Point2<f64>)> = gt
            .people
            .iter()
            .filter(|p| (laser && p.visible_to_laser) || (depth && p.visible_to_camera))
            .map(|p| {
                let q = gt
                    .robot
                    .inverse_transform_point(nalgebra::Point2::new(p.x, p.y));
                (p.id as u64, q)
            })
            .collect();
        let hyps: Vec<(u64, nalgebra::Point2<f64>)> = tracks
            .iter()
            .map(|t| (t.id, nalgebra::Point2::new(t.x, t.y)))
            .collect();
        self.acc.update_points(&vis, &hyps)?;
        Ok(())
    }
}

/// `track-sim --dump`: every reported track with what is near it in the world.
struct Dump {
    w: std::io::BufWriter<std::fs::File>,
    scenario: String,
    /// Low static obstacles (what a 2D laser at leg height sees): footprint distance functions.
    statics: Vec<idtrack_sim::geom::Shape>,
}

impl Dump {
    fn write(
        &mut self,
        name: &str,
        gt: &idtrack_core::GroundTruthFrame,
        tracks: &[Track],
        laser: bool,
        depth: bool,
    ) -> Result<()> {
        for t in tracks {
            let w = gt.robot.transform_point(nalgebra::Point2::new(t.x, t.y));
            let near = |vis: bool| {
                gt.people
                    .iter()
                    .filter(|p| {
                        !vis || (laser && p.visible_to_laser) || (depth && p.visible_to_camera)
                    })
                    .map(|p| (p.x - w.x).hypot(p.y - w.y))
                    .fold(f64::INFINITY, f64::min)
            };
            let d_static = self
                .statics
                .iter()
                .map(|s| s.distance([w.x, w.y]).0)
                .fold(f64::INFINITY, f64::min);
            writeln!(
                self.w,
                "{},{name},{:.3},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{}",
                self.scenario,
                gt.stamp.secs_f64(),
                t.id,
                w.x,
                w.y,
                gt.robot.theta,
                near(true),
                near(false),
                d_static,
                t.x.hypot(t.y),
                t.age,
                t.hits,
                t.is_occluded as u8
            )?;
        }
        Ok(())
    }
}

/// Laser-only, depth-only and fused tracking on simulated scenarios, scored with CLEAR-MOT against
/// the people each sensor can see.
pub fn track_sim(a: TrackSimArgs) -> Result<()> {
    use idtrack_core::SensorMessage;
    let cfg = read_config(&a.config)?;
    let model = load_model(&a.model)?;
    let mut rows = Vec::new();
    let mut dump_file = match &a.dump {
        Some(p) => {
            let mut w = std::io::BufWriter::new(
                std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
            );
            writeln!(w, "scenario,sensors,t,id,wx,wy,robot_theta,d_visible,d_person,d_static,range,age,hits,occluded")?;
            Some(w)
        }
        None => None,
    };
    for name in &a.scenarios {
        let sc = idtrack_sim::Scenario::load(name)?;
        let mut sim = idtrack_sim::Simulator::new(&sc, a.seed)?;
        let mut ctrl = idtrack_sim::GroundTruthController::for_scenario(&sc);
        let laser_mount = sim.laser_mount();
        let camera_mount = sim.camera_mount();
        let mut info = sim.camera_info();
        let mot = idtrack_eval::MotConfig {
            max_dist: a.max_dist,
            ..Default::default()
        };
        let mk = |name| -> Result<Scored> {
            Ok(Scored {
                name,
                tracker: PersonTracker::with_classifier(cfg, model.clone())?,
                acc: idtrack_eval::MotAccumulator::new(mot)?,
                pending: None,
            })
        };
        let (mut laser, mut depth, mut fused) = (mk("laser")?, mk("depth")?, mk("fused")?);
        let mut dump = dump_file.take().map(|w| Dump {
            w,
            scenario: name.clone(),
            statics: sim
                .static_prims()
                .iter()
                .filter(|p| p.z0 < laser_mount.z && p.z1 > laser_mount.z)
                .map(|p| p.shape)
                .collect(),
        });
        // Odometry (50 Hz) is interpolated to each sensor frame's stamp (see OdomBuffer);
        // `--odom-latest` uses the last message as is, for comparison.
        let mut odom_buf = idtrack_track::OdomBuffer::default();
        let mut last_odom = None;
        let odom_at =
            |s: Stamp, buf: &idtrack_track::OdomBuffer, last: Option<idtrack_core::Pose2D>| {
                if a.odom_latest {
                    last
                } else {
                    buf.at(s)
                }
            };
        let t0 = std::time::Instant::now();
        let limit = a.seconds.unwrap_or(f64::INFINITY);
        while !sim.is_done() && sim.time() < limit {
            for m in sim.step(&mut ctrl) {
                match &m {
                    SensorMessage::Robot(r) => {
                        odom_buf.push(r.stamp, r.odom);
                        last_odom = Some(r.odom);
                    }
                    SensorMessage::CameraInfo { info: i, .. } => info = *i,
                    SensorMessage::Scan(s) => {
                        let odom = odom_at(s.stamp, &odom_buf, last_odom);
                        let t = laser.tracker.process_scan(s, &laser_mount, odom)?;
                        laser.pending = Some((s.stamp, t));
                        let t = fused.tracker.process_scan(s, &laser_mount, odom)?;
                        fused.pending = Some((s.stamp, t));
                    }
                    SensorMessage::Depth(d) => {
                        let odom = odom_at(d.stamp, &odom_buf, last_odom);
                        let t = depth.tracker.process_depth(d, &info, &camera_mount, odom)?;
                        depth.pending = Some((d.stamp, t));
                        fused.tracker.add_depth(d, &info, &camera_mount, odom)?;
                    }
                    SensorMessage::GroundTruth(gt) => {
                        laser.score(gt, true, false, &mut dump)?;
                        depth.score(gt, false, true, &mut dump)?;
                        fused.score(gt, true, true, &mut dump)?;
                    }
                    _ => {}
                }
            }
        }
        dump_file = dump.map(|d| d.w);
        eprintln!(
            "{name}: {:.0} s simulated in {:.1} s",
            sim.time(),
            t0.elapsed().as_secs_f64()
        );
        for s in [&laser, &depth, &fused] {
            let st = s.tracker.stats();
            eprintln!(
                "  {}: {} legs, {} laser people, {} depth people, {} tracks created, {} confirmed",
                s.name,
                st.legs,
                st.laser_people,
                st.depth_people,
                st.tracks_created,
                st.tracks_confirmed
            );
            let m = s.acc.metrics();
            rows.push(format!(
                "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |",
                s.name,
                m.mota,
                m.motp,
                m.precision,
                m.recall,
                m.num_switches,
                m.num_false_positives,
                m.num_misses,
                m.num_frames
            ));
        }
    }
    let head = "| scenario | sensors | MOTA | MOTP (m) | precision | recall | ID switches | false positives | misses | frames |\n|---|---|---|---|---|---|---|---|---|---|";
    let table = format!("{head}\n{}\n", rows.join("\n"));
    print!("{table}");
    if let Some(p) = &a.markdown {
        std::fs::write(p, &table).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
