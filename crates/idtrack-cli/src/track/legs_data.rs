//! The scans `legs train|eval` learn from: leg_tracker's bags read from `--data`, and the
//! simulator's scans for `--sim`, handed to `idtrack_track::training` to label.
use super::legs::{DataArgs, TrainArgs};
use anyhow::{bail, Context, Result};
use idtrack_core::Stamp;
use idtrack_io::Bag;
use idtrack_track::training::{
    bag_salt, simulated_samples, Labeller, LoadStats, Sample, Split, Variant,
};
use idtrack_track::LegDetector;

/// Every combination of `--decimate` and `--range-noise`.
pub(super) fn variants(a: &TrainArgs) -> Result<Vec<Variant>> {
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
    let v = Variant::grid(&a.decimate, &a.range_noise);
    if v.is_empty() {
        bail!("--decimate and --range-noise must each list at least one value");
    }
    Ok(v)
}

/// Labelled samples of every positive and negative bag in `--data`, in file name order.
pub(super) fn load_samples(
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
    let labeller = Labeller {
        det,
        variants,
        split: Split {
            block_secs: d.block_secs,
            test_every: d.test_every,
            positives_by_bag: by_bag,
            match_radius: d.match_radius,
            cv: d.cv,
        },
    };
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
        let (mut n, mut ntest) = (0, 0);
        let t0 = scans.first().map(|s| s.stamp).unwrap_or_default();
        for (scan, (_, legs)) in scans.iter().zip(&marks) {
            let secs = scan.stamp.secs_since(t0);
            let s =
                labeller.positive_scan(scan, legs, secs, bag_test, bag_salt(name), &src, stats)?;
            n += s.len();
            ntest += s.iter().filter(|s| s.test).count();
            out.extend(s);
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
                let t0 = *t0.get_or_insert(scan.stamp);
                let secs = scan.stamp.secs_since(t0);
                let salt = bag_salt(name) ^ bag_salt(topic);
                let s =
                    labeller.negative_scan(&scan, secs, salt, &format!("{src}:{topic}"), stats)?;
                let t = s.iter().filter(|s| s.test).count();
                ntest += t;
                ntrain += s.len() - t;
                out.extend(s);
            }
        }
        eprintln!(
            "{name}: topics {topics:?}, {ntrain} training and {ntest} test segments (all negative)"
        );
    }
    Ok(out)
}

/// Labelled segments of `seconds` of each simulated scenario (training only; see
/// [`simulated_samples`] for the labels).
pub(super) fn sim_samples(
    names: &[String],
    seconds: f64,
    det: &LegDetector,
    variants: &[Variant],
) -> Result<Vec<Sample>> {
    use idtrack_core::{RunMessage, SensorMessage};
    let mut out = Vec::new();
    for name in names {
        let mut sc = idtrack_sim::Scenario::load(name)?;
        sc.camera.enabled = false;
        let mut sim = idtrack_sim::Simulator::new(&sc, 7)?;
        let mut ctrl = idtrack_sim::GroundTruthController::for_scenario(&sc);
        let (mut npos, mut nneg) = (0, 0);
        while !sim.is_done() && sim.time() < seconds {
            let msgs = sim.step(&mut ctrl);
            if !msgs
                .iter()
                .any(|m| matches!(m, RunMessage::Sensor(SensorMessage::Scan(_))))
            {
                continue;
            }
            let Some((scan, pose)) = sim.last_scan() else {
                continue;
            };
            let legs: Vec<[[f64; 2]; 2]> = sim.people().iter().map(|p| p.legs()).collect();
            let s = simulated_samples(det, variants, scan, pose, &legs, bag_salt(name), name)?;
            let p = s.iter().filter(|s| s.y).count();
            npos += p;
            nneg += s.len() - p;
            out.extend(s);
        }
        eprintln!("sim {name}: {npos} leg and {nneg} clutter segments (training only)");
    }
    Ok(out)
}
