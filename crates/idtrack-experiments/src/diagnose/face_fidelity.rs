//! `idtrack diagnose face-fidelity`: is the statistical face model faithful in closed loop? One
//! closed-loop run driven by the REAL networks (as `--faces real`); on every image the real faces
//! and the model's faces (drawn on the same ground truth, not fed to the method) are matched to the
//! people whose face the simulator pasted, exactly as `calibrate-faces` matches them, and compared:
//! detection / correct / wrong / unknown per bin, detections matched to nobody, the box centre's
//! column offset from the projected head (bias, spread, the part explained by the face turning,
//! the split between a face's episodes and within one, its autocorrelation over time) and how
//! often a correctly named face's heading is nearer another person than its own (what SNNTS's
//! gate sees).
//!
//! Needs the real networks (the `real-faces` feature); about 0.05-0.2 s of CPU per image.

use crate::calibrate::match_faces;
use crate::face_model::{FaceModel, FaceModelParams, FaceOutcome};
use crate::runner::{gallery_names, run_seed, RunSettings, SimFaceSource};
use crate::Method;
use anyhow::Context;
use idtrack_core::{FaceObservation, GroundTruthFrame, RgbImage};
use idtrack_face::FaceRecogniser;
use idtrack_fusion::CameraGeometry;
use idtrack_sim::FaceSet;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::io::Write;
use std::rc::Rc;
use std::sync::Arc;

/// One visible (pasted) face in one image, as one source saw it.
#[derive(Clone)]
struct Row {
    src: &'static str,
    t: f64,
    person: u32,
    bin: (usize, usize),
    distance_m: f64,
    /// Signed face yaw, degrees.
    yaw_deg: f64,
    u_head: f64,
    /// `FaceView::surface_shift_px`: where the pasted face is drawn relative to the projected head.
    surface_shift_px: f64,
    outcome: FaceOutcome,
    /// Box centre column minus the projected head column (NaN when not detected).
    u_err: f64,
    /// Bearing (deg) from the face's column to the nearest OTHER person's head, minus to its own
    /// head, for detected faces (positive: nearer its own); NaN if nobody else is in front.
    margin_deg: f64,
    fx: f64,
    face_px: f64,
}

/// A detection matched to no pasted face.
struct Unmatched {
    src: &'static str,
    name: String,
    /// Nearest person (by column) in front of the camera: is their face pasted, distance, column gap.
    nearest: Option<(bool, f64, f64, String)>,
}

#[derive(Default)]
struct Log {
    rows: Vec<Row>,
    unmatched: Vec<Unmatched>,
    images: u64,
    /// Images the real networks failed on (their real side is empty; counted, first one printed).
    failed: u64,
}

struct Logger {
    real: FaceRecogniser,
    model: FaceModel,
    gallery: Vec<String>,
    log: Rc<RefCell<Log>>,
    /// `head_columns`: hand the method the real names at the projected head centres (is it the
    /// box columns or the names that make the methods differ?).
    head_columns: bool,
}

fn head_bearing(camera: &CameraGeometry, u: f64) -> f64 {
    ((u - camera.info.cx) / camera.info.fx).atan().to_degrees()
}

fn record(
    log: &mut Log,
    src: &'static str,
    gt: &GroundTruthFrame,
    camera: &CameraGeometry,
    faces: &[FaceObservation],
) {
    let params = FaceModelParams::default_params();
    let views = params.visible_faces(gt, camera);
    let matched = match_faces(&views, faces);
    // Projected heads of everyone in front (pasted or not).
    let heads: Vec<(usize, f64, f64)> = (0..gt.people.len())
        .filter_map(|k| {
            let p = &gt.people[k];
            let q = gt
                .robot
                .inverse_transform_point(nalgebra::Point2::new(p.x, p.y));
            let (u, _) = camera.project(q.x, q.y, p.z)?;
            Some((k, u, camera.range(q.x, q.y)))
        })
        .collect();
    for (bv, m) in views.iter().zip(&matched) {
        let p = &gt.people[bv.person];
        let shift = bv.view.surface_shift_px;
        let (outcome, u_err, margin) = match m {
            None => (FaceOutcome::NotDetected, f64::NAN, f64::NAN),
            Some(i) => {
                let f = &faces[*i];
                let o = if f.name == p.name {
                    FaceOutcome::Correct
                } else if f.is_known() {
                    FaceOutcome::Wrong
                } else {
                    FaceOutcome::Unknown
                };
                let b = head_bearing(camera, f.u);
                let own = (b - head_bearing(camera, bv.view.u)).abs();
                let other = heads
                    .iter()
                    .filter(|h| h.0 != bv.person)
                    .map(|h| (b - head_bearing(camera, h.1)).abs())
                    .fold(f64::NAN, f64::min);
                (o, f.u - bv.view.u, other - own)
            }
        };
        log.rows.push(Row {
            src,
            t: gt.stamp.secs_f64(),
            person: p.id,
            bin: bv.bin,
            distance_m: bv.view.distance_m,
            yaw_deg: bv.view.yaw_deg,
            u_head: bv.view.u,
            surface_shift_px: shift,
            outcome,
            u_err,
            margin_deg: margin,
            fx: camera.info.fx,
            face_px: bv.view.face_px,
        });
    }
    for (i, f) in faces.iter().enumerate() {
        if matched.contains(&Some(i)) {
            continue;
        }
        let nearest = heads
            .iter()
            .min_by(|a, b| (a.1 - f.u).abs().total_cmp(&(b.1 - f.u).abs()))
            .map(|h| {
                (
                    gt.people[h.0].face_visible,
                    h.2,
                    f.u - h.1,
                    gt.people[h.0].name.clone(),
                )
            });
        log.unmatched.push(Unmatched {
            src,
            name: f.name.clone(),
            nearest,
        });
    }
}

impl SimFaceSource for Logger {
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        let real = self.real.recognise(img, &camera.info);
        let model = self.model.observe(img.stamp, gt, camera, &self.gallery);
        let mut log = self.log.borrow_mut();
        let mut real = real.unwrap_or_else(|e| {
            log.failed += 1;
            if log.failed == 1 {
                eprintln!("warning: recognition failed (counted): {e:#}");
            }
            Vec::new()
        });
        log.images += 1;
        record(&mut log, "real", gt, camera, &real);
        record(&mut log, "model", gt, camera, &model);
        if self.head_columns {
            // The real names, each box moved onto its person's projected head centre.
            let views = self.model.params().visible_faces(gt, camera);
            for (bv, m) in views.iter().zip(match_faces(&views, &real)) {
                if let Some(i) = m {
                    let f = &mut real[i];
                    f.bbox.x += bv.view.u - f.u;
                    f.u = bv.view.u;
                }
            }
        }
        real
    }
    fn describe(&self) -> String {
        "real networks, model logged beside".into()
    }
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

fn summarise(log: &Log, rate_hz: f64, out: &mut dyn Write) -> std::io::Result<()> {
    writeln!(
        out,
        "{} images ({} failed in the real networks)",
        log.images, log.failed
    )?;
    for src in ["real", "model"] {
        let rows: Vec<&Row> = log.rows.iter().filter(|r| r.src == src).collect();
        writeln!(out, "\n=== {src}: {} pasted-face trials", rows.len())?;
        // Rates per bin.
        let mut bins: BTreeMap<(usize, usize), [u64; 4]> = BTreeMap::new();
        for r in &rows {
            let e = bins.entry(r.bin).or_default();
            e[match r.outcome {
                FaceOutcome::NotDetected => 0,
                FaceOutcome::Correct => 1,
                FaceOutcome::Wrong => 2,
                FaceOutcome::Unknown => 3,
            }] += 1;
        }
        writeln!(out, "bin (dist,yaw): n  det  ok|det  wrong|det")?;
        for (b, c) in &bins {
            let n = c.iter().sum::<u64>();
            let det = n - c[0];
            writeln!(
                out,
                "  {:?}: {:>5} {:.2} {:.2} {:.3}",
                b,
                n,
                det as f64 / n.max(1) as f64,
                c[1] as f64 / det.max(1) as f64,
                c[2] as f64 / det.max(1) as f64
            )?;
        }
        let tot: [u64; 4] = bins.values().fold([0; 4], |a, c| {
            [a[0] + c[0], a[1] + c[1], a[2] + c[2], a[3] + c[3]]
        });
        writeln!(
            out,
            "  all: not det {} correct {} wrong {} unknown {}",
            tot[0], tot[1], tot[2], tot[3]
        )?;
        // Unmatched detections.
        let um: Vec<&Unmatched> = log.unmatched.iter().filter(|u| u.src == src).collect();
        let known = um
            .iter()
            .filter(|u| u.name != idtrack_core::UNKNOWN)
            .count();
        let named_as_nearest = um
            .iter()
            .filter(|u| u.nearest.as_ref().is_some_and(|n| n.3 == u.name))
            .count();
        let near_hidden = um
            .iter()
            .filter(|u| u.nearest.as_ref().is_some_and(|n| !n.0 && n.2.abs() < 40.0))
            .count();
        writeln!(out,
            "unmatched detections: {} ({:.3}/image), {known} with a name ({named_as_nearest} the nearest person's), {near_hidden} within 40 px of a head whose face is not pasted",
            um.len(),
            um.len() as f64 / log.images.max(1) as f64
        )?;
        for u in um.iter().take(12) {
            writeln!(out, "    {} nearest {:?}", u.name, u.nearest)?;
        }
        // Offsets.
        let det: Vec<&&Row> = rows.iter().filter(|r| r.u_err.is_finite()).collect();
        writeln!(
            out,
            "column offset (box centre - projected head), px, per distance bin:"
        )?;
        for d in 0..6 {
            let e: Vec<f64> = det
                .iter()
                .filter(|r| r.bin.0 == d)
                .map(|r| r.u_err)
                .collect();
            if e.len() < 5 {
                continue;
            }
            let (m, s) = mean_std(&e);
            let res: Vec<f64> = det
                .iter()
                .filter(|r| r.bin.0 == d && r.surface_shift_px.is_finite())
                .map(|r| r.u_err - r.surface_shift_px)
                .collect();
            let (m2, s2) = mean_std(&res);
            let rel: Vec<f64> = det
                .iter()
                .filter(|r| r.bin.0 == d && r.surface_shift_px.is_finite())
                .map(|r| (r.u_err - r.surface_shift_px) / r.face_px)
                .collect();
            let (m3, s3) = mean_std(&rel);
            writeln!(out,
                "  dist bin {d}: n {:>4} mean {m:+.1} std {s:.1}; minus face-surface shift: mean {m2:+.1} std {s2:.1}; in face heights mean {m3:+.3} std {s3:.3}",
                e.len()
            )?;
        }
        // Regression of u_err on the face-surface shift (through the origin).
        let (sxy, sxx) =
            det.iter()
                .filter(|r| r.surface_shift_px.is_finite())
                .fold((0.0, 0.0), |a, r| {
                    (
                        a.0 + r.u_err * r.surface_shift_px,
                        a.1 + r.surface_shift_px.powi(2),
                    )
                });
        writeln!(
            out,
            "  slope of offset on face-surface shift: {:.2}",
            sxy / sxx.max(1e-9)
        )?;
        // Offsets relative to face size (px / face_px ~ metres at the face).
        // Episodes: contiguous runs of a person's pasted face.
        let gap = 1.6 / rate_hz;
        let mut by_person: BTreeMap<u32, Vec<&Row>> = BTreeMap::new();
        for r in &rows {
            by_person.entry(r.person).or_default().push(r);
        }
        let mut ep_means = Vec::new();
        let mut within = Vec::new();
        let lags = [1usize, 2, 3, 5, 10, 20, 30];
        let mut ac: Vec<(f64, f64, f64, u64)> = vec![(0.0, 0.0, 0.0, 0); lags.len()];
        let mut all_res = Vec::new();
        let mut episodes = 0;
        for rs in by_person.values() {
            let mut start = 0;
            for k in 1..=rs.len() {
                if k == rs.len() || rs[k].t - rs[k - 1].t > gap {
                    episodes += 1;
                    let ep = &rs[start..k];
                    let res: Vec<Option<f64>> = ep
                        .iter()
                        .map(|r| {
                            (r.u_err.is_finite() && r.surface_shift_px.is_finite())
                                .then_some(r.u_err - r.surface_shift_px)
                        })
                        .collect();
                    let vals: Vec<f64> = res.iter().flatten().copied().collect();
                    all_res.extend(vals.iter().copied());
                    if vals.len() >= 5 {
                        let (m, _) = mean_std(&vals);
                        ep_means.push(m);
                        within.extend(vals.iter().map(|v| v - m));
                    }
                    for (li, &lag) in lags.iter().enumerate() {
                        for a in 0..res.len().saturating_sub(lag) {
                            if let (Some(x), Some(y)) = (res[a], res[a + lag]) {
                                ac[li].0 += x * y;
                                ac[li].1 += x * x;
                                ac[li].2 += y * y;
                                ac[li].3 += 1;
                            }
                        }
                    }
                    start = k;
                }
            }
        }
        let (_, s_between) = mean_std(&ep_means);
        let (_, s_within) = mean_std(&within);
        let (m_all, s_all) = mean_std(&all_res);
        writeln!(out,
            "residual (offset - face-surface shift): mean {m_all:+.1} std {s_all:.1}; {episodes} episodes, {} with >= 5 detections: std of episode means {s_between:.1}, within episodes {s_within:.1}",
            ep_means.len()
        )?;
        // Autocorrelation of the residual about its overall mean.
        let mut line = String::from("  autocorrelation of residual at lag (images):");
        for (li, &lag) in lags.iter().enumerate() {
            let (sxy, sxx, syy, n) = ac[li];
            let c = (sxy - n as f64 * m_all * m_all)
                / ((sxx - n as f64 * m_all * m_all).max(1e-9).sqrt()
                    * (syy - n as f64 * m_all * m_all).max(1e-9).sqrt());
            line += &format!(" {lag}:{c:.2}(n{n})");
        }
        writeln!(out, "{line}")?;
        // What SNNTS's gate sees: correctly named faces nearer another head than their own.
        let named: Vec<&&&Row> = det
            .iter()
            .filter(|r| r.outcome == FaceOutcome::Correct && r.margin_deg.is_finite())
            .collect();
        let wrong_side = named.iter().filter(|r| r.margin_deg < 0.0).count();
        let close = named.iter().filter(|r| r.margin_deg < 3.0).count();
        writeln!(out,
            "correct names with another head in front: {}; nearer the other head: {wrong_side} ({:.1} %), margin < 3 deg: {close} ({:.1} %)",
            named.len(),
            100.0 * wrong_side as f64 / named.len().max(1) as f64,
            100.0 * close as f64 / named.len().max(1) as f64
        )?;
        let heading_err: Vec<f64> = det
            .iter()
            .map(|r| (r.u_err / r.fx).atan().to_degrees())
            .collect();
        let (mh, sh) = mean_std(&heading_err);
        writeln!(
            out,
            "heading error of detected faces: mean {mh:+.2} deg, std {sh:.2} deg"
        )?;
    }
    Ok(())
}

/// What to run.
#[derive(Debug, Clone)]
pub struct FaceFidelityOptions {
    pub exp: String,
    pub method: Method,
    pub seed: u64,
    /// Cut the scenario to this many seconds.
    pub duration_s: Option<f64>,
    pub camera_rate_hz: f64,
    /// Also write every pasted face's row here (CSV).
    pub csv: Option<std::path::PathBuf>,
    /// The model's parameter file (default: the shipped measured file).
    pub face_params: Option<std::path::PathBuf>,
    /// Hand the method the real names at the projected head centres (is it the box columns or
    /// the names that make the methods differ?).
    pub head_columns: bool,
}

/// Runs one seed driven by the real networks and writes the comparison of real and model faces.
pub fn face_fidelity(o: &FaceFidelityOptions, out: &mut dyn Write) -> anyhow::Result<()> {
    let (exp, method, seed, seconds, rate) =
        (&o.exp, o.method, o.seed, o.duration_s, o.camera_rate_hz);
    let settings = RunSettings {
        duration_s: seconds,
        camera_rate_hz: Some(rate),
        methods: vec![method],
    };
    crate::runner::scenario(exp, &settings)?; // checks the experiment name
    let log = Rc::new(RefCell::new(Log::default()));
    let face_set = Arc::new(FaceSet::embedded()?);
    let real = crate::real_faces::recogniser(None, None)?;
    let real = RefCell::new(Some(real));
    let gallery = gallery_names();
    let params = match &o.face_params {
        Some(f) => FaceModelParams::load(f)?,
        None => FaceModelParams::default_params(),
    };
    let t0 = std::time::Instant::now();
    let mut make = |s: u64| -> anyhow::Result<Box<dyn SimFaceSource>> {
        Ok(Box::new(Logger {
            real: real
                .borrow_mut()
                .take()
                .ok_or_else(|| anyhow::anyhow!("one run only"))?,
            model: FaceModel::new(params.clone(), s),
            gallery: gallery.clone(),
            log: log.clone(),
            head_columns: o.head_columns,
        }))
    };
    let res = run_seed(exp, seed, &settings, &mut make, &face_set, &mut |m| {
        eprintln!("{m}")
    })?;
    for (m, r) in &res {
        eprintln!(
            "{}: mota {:.3} incorrect {:.3} following {:?} ({:.0} s)",
            m.key(),
            r.values["mota"],
            r.values["frames_incorrect"],
            r.follow.as_ref().map(|f| f.following_at_end),
            t0.elapsed().as_secs_f64()
        );
    }
    let log = log.borrow();
    if let Some(path) = &o.csv {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
        );
        writeln!(f, "src,t,person,dbin,ybin,distance_m,yaw_deg,u_head,surface_shift_px,outcome,u_err,margin_deg,face_px")?;
        for r in &log.rows {
            writeln!(
                f,
                "{},{:.3},{},{},{},{:.3},{:.1},{:.1},{:.2},{:?},{:.2},{:.2},{:.1}",
                r.src,
                r.t,
                r.person,
                r.bin.0,
                r.bin.1,
                r.distance_m,
                r.yaw_deg,
                r.u_head,
                r.surface_shift_px,
                r.outcome,
                r.u_err,
                r.margin_deg,
                r.face_px
            )?;
        }
    }
    summarise(&log, rate, out)?;
    Ok(())
}
