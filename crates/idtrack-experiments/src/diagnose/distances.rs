//! `idtrack diagnose appearance-distances`: the appearance descriptor's distances between images
//! of one person (at least 5 s apart) and of two people, per image and for means of 10
//! consecutive images (what the improved fusion's appearance cue compares), with the shares below
//! a few thresholds. People are placed at their true positions (the tracker is left out, so the
//! numbers are the descriptor's own) and skipped while within 0.8 m of another. The default
//! improved fusion drives the closed-loop experiments.

use crate::face_model::FaceModelParams;
use crate::pipeline::pipeline;
use crate::runner::{follow_mode, gallery_names, scenario, ModelFaces, Rig, RunSettings};
use crate::Method;
use idtrack_core::{RunMessage, SensorMessage};
use idtrack_fusion::CameraGeometry;
use idtrack_sim::{FaceSet, Simulator};
use std::io::Write;
use std::sync::Arc;

/// Runs every experiment and seed (cut to `duration_s`) and writes the distance quantiles, per
/// pair of people, and the shares of pairs at or below 2, 3, 4 and 6.
pub fn distances(
    exps: &[String],
    seeds: &[u64],
    duration_s: Option<f64>,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    use idtrack_fusion::appearance::extract;
    use idtrack_fusion::{AppearanceConfig, AppearanceDescriptor, AppearanceMean};
    let face_set = Arc::new(FaceSet::embedded()?);
    let cfg = AppearanceConfig::default();
    // (run, name, time, descriptor)
    let mut all: Vec<(usize, String, f64, AppearanceDescriptor)> = Vec::new();
    let mut run = 0;
    for exp in exps {
        for &seed in seeds {
            run += 1;
            let settings = RunSettings {
                duration_s,
                ..RunSettings::default()
            };
            let sc = scenario(exp, &settings)?;
            let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
            let cm = sim.camera_mount();
            let cam = CameraGeometry::new(sim.camera_info(), cm);
            let driver = match follow_mode(&sc)? {
                Some(m) => vec![pipeline(Method::Improved, &sim, Some(&m))?],
                None => vec![],
            };
            let mut faces =
                ModelFaces::new(FaceModelParams::default_params(), gallery_names(), seed);
            let mut rig = Rig::new(&mut faces, driver, cm);
            while !sim.is_done() {
                let msgs = sim.step(&mut rig);
                let find = |f: &dyn Fn(&RunMessage) -> bool| msgs.iter().find(|m| f(m));
                let (
                    Some(RunMessage::Sensor(SensorMessage::Rgb(rgb))),
                    Some(RunMessage::Sensor(SensorMessage::Depth(depth))),
                    Some(RunMessage::GroundTruth(gt)),
                ) = (
                    find(&|m| matches!(m, RunMessage::Sensor(SensorMessage::Rgb(_)))),
                    find(&|m| matches!(m, RunMessage::Sensor(SensorMessage::Depth(_)))),
                    find(&|m| matches!(m, RunMessage::GroundTruth(_))),
                )
                else {
                    continue;
                };
                let people = gt.people_in_base();
                let alone = |p: &(u32, &str, f64, f64)| {
                    people
                        .iter()
                        .all(|q| q.0 == p.0 || (q.2 - p.2).hypot(q.3 - p.3) > 0.8)
                };
                let tracks: Vec<_> = people
                    .iter()
                    .filter(|p| alone(p))
                    .map(|p| {
                        idtrack_fusion::history::track(p.0 as u64, rgb.stamp, p.2, p.3, 0.0, 0.0)
                    })
                    .collect();
                for (id, d) in extract(rgb, depth, &cam, &tracks, &cfg)? {
                    if let (Ok(d), Some(p)) = (d, people.iter().find(|p| p.0 as u64 == id)) {
                        all.push((run, p.1.to_string(), rgb.stamp.secs_f64(), d));
                    }
                }
            }
            eprintln!("{exp} seed {seed}: {} descriptors so far", all.len());
        }
    }
    // Means of 10 consecutive images of one person (within 1 s).
    let mut means: Vec<(usize, String, f64, AppearanceDescriptor)> = Vec::new();
    let mut cur: Option<(usize, String, f64, AppearanceMean)> = None;
    let mut sorted: Vec<&(usize, String, f64, AppearanceDescriptor)> = all.iter().collect();
    sorted.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)).then(a.2.total_cmp(&b.2)));
    for (r, n, t, d) in sorted {
        let fresh = !matches!(&cur, Some((cr, cn, ct, _)) if cr == r && cn == n && t - ct < 1.0);
        if fresh {
            cur = Some((*r, n.clone(), *t, AppearanceMean::new(0)));
        }
        let c = cur.as_mut().expect("set");
        c.3.add(d);
        if c.3.samples == 10 {
            means.push((c.0, c.1.clone(), c.2, c.3.descriptor().expect("samples")));
            cur = None;
        }
    }
    for (label, set, step) in [
        ("per image", &all, 7usize),
        ("means of 10 images", &means, 1),
    ] {
        let (mut same, mut diff) = (Vec::new(), Vec::new());
        let mut pairs: std::collections::BTreeMap<(String, String), Vec<f64>> = Default::default();
        let pick: Vec<_> = set.iter().step_by(step).collect();
        for (i, a) in pick.iter().enumerate() {
            for b in &pick[i + 1..] {
                if a.0 != b.0 || (a.2 - b.2).abs() < 5.0 {
                    continue;
                }
                let d = a.3.distance(&b.3);
                let key = if a.1 <= b.1 {
                    (a.1.clone(), b.1.clone())
                } else {
                    (b.1.clone(), a.1.clone())
                };
                pairs.entry(key).or_default().push(d);
                if a.1 == b.1 {
                    same.push(d)
                } else {
                    diff.push(d)
                }
            }
        }
        same.sort_by(f64::total_cmp);
        diff.sort_by(f64::total_cmp);
        let q = |v: &[f64], p: f64| {
            v.get(((v.len() as f64 - 1.0) * p) as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        writeln!(out,
            "{label}: same person ({} pairs) median {:.2}, 90 % {:.2}, 95 % {:.2}, 99 % {:.2}, max {:.2}; different people ({} pairs) 1 % {:.2}, 5 % {:.2}, 10 % {:.2}, median {:.2}",
            same.len(), q(&same, 0.5), q(&same, 0.9), q(&same, 0.95), q(&same, 0.99), q(&same, 1.0),
            diff.len(), q(&diff, 0.01), q(&diff, 0.05), q(&diff, 0.1), q(&diff, 0.5)
        )?;
        for ((x, y), v) in &mut pairs {
            v.sort_by(f64::total_cmp);
            let q = |p: f64| v[((v.len() as f64 - 1.0) * p) as usize];
            writeln!(
                out,
                "  {x} / {y}: {} pairs, 1 % {:.2}, 5 % {:.2}, median {:.2}, 95 % {:.2}, 99 % {:.2}",
                v.len(),
                q(0.01),
                q(0.05),
                q(0.5),
                q(0.95),
                q(0.99)
            )?;
        }
        for thr in [2.0, 3.0, 4.0, 6.0] {
            let s = same.iter().filter(|d| **d <= thr).count() as f64 / same.len().max(1) as f64;
            let o = diff.iter().filter(|d| **d <= thr).count() as f64 / diff.len().max(1) as f64;
            writeln!(
                out,
                "  <= {thr}: same {:.1} %, different {:.2} %",
                100.0 * s,
                100.0 * o
            )?;
        }
    }
    Ok(())
}
