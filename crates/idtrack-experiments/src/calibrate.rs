//! Measuring the face recogniser on the simulator's images: the parameters of [`crate::face_model`].
//!
//! For every rendered image, every person whose face the simulator pasted (`face_visible`) is a
//! trial: it is *detected* if a recognised face's box contains the projected head centre (or its
//! centre lies within 0.7 of a face height of it), and then *correct*, *wrong* or *unknown* by the
//! name. Trials are binned by distance and face yaw as the model is. Detections matching nobody
//! are false detections. Bins with fewer than [`MIN_SAMPLES`] trials take the values of the
//! nearest measured bin of the same distance (then the same yaw), bounded by the bins one step
//! nearer and one step more frontal ([`FaceModelParams::bound_unmeasured`]), and the report says
//! how many did.

use crate::face_model::{forget_hidden, BinnedView, FaceModelParams, FaceOutcome};
use idtrack_core::{
    CameraInfo, ControlInput, Controller, FaceObservation, RgbImage, SensorMessage, Twist,
};
use idtrack_fusion::CameraGeometry;
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::collections::HashMap;
use std::fmt::Write;

/// Bins with fewer trials borrow from neighbours.
pub const MIN_SAMPLES: u64 = 8;

/// Anything that recognises faces in an image (the real [`idtrack_face::FaceRecogniser`] in the
/// CLI; a scripted one in tests).
pub trait RecogniseFaces {
    fn recognise(
        &mut self,
        img: &RgbImage,
        camera: &CameraInfo,
    ) -> anyhow::Result<Vec<FaceObservation>>;
}

#[derive(Default, Clone)]
struct Bin {
    trials: u64,
    detected: u64,
    correct: u64,
    wrong: u64,
}

/// Counts gathered from images; turned into parameters by [`Tally::params`].
pub struct Tally {
    template: FaceModelParams,
    bins: Vec<Vec<Bin>>,
    u_err: Vec<Vec<f64>>,
    box_ratio: Vec<f64>,
    frames: u64,
    false_detections: u64,
    /// Per person: last (bin, outcome) for the persistence estimate.
    last: HashMap<u32, ((usize, usize), FaceOutcome)>,
    repeats: u64,
    pairs: u64,
    /// Expected repeats by chance (sum of squared outcome shares of the bin) over the same pairs.
    chance: f64,
    pair_bins: Vec<(usize, usize)>,
}

impl Tally {
    pub fn new() -> Self {
        let template = FaceModelParams::placeholder();
        let (nd, ny) = (
            template.distance_edges_m.len(),
            template.yaw_edges_deg.len(),
        );
        Tally {
            bins: vec![vec![Bin::default(); ny]; nd],
            u_err: vec![Vec::new(); nd],
            box_ratio: Vec::new(),
            frames: 0,
            false_detections: 0,
            last: HashMap::new(),
            repeats: 0,
            pairs: 0,
            chance: 0.0,
            pair_bins: Vec::new(),
            template,
        }
    }

    /// One image: the ground truth at its stamp and what the recogniser reported.
    pub fn add(
        &mut self,
        gt: &idtrack_core::GroundTruthFrame,
        camera: &CameraGeometry,
        faces: &[FaceObservation],
    ) {
        self.frames += 1;
        let mut used = vec![false; faces.len()];
        let views = self.template.visible_faces(gt, camera);
        forget_hidden(&mut self.last, gt, &views);
        for BinnedView { person, view, bin } in views {
            let person = &gt.people[person];
            // The recognised face for this person: box contains the head, or nearest centre.
            let best = faces
                .iter()
                .enumerate()
                .filter(|(i, _)| !used[*i])
                .map(|(i, f)| {
                    let d = (f.u - view.u).hypot(f.v - view.v);
                    let inside = view.u >= f.bbox.x
                        && view.u <= f.bbox.x + f.bbox.w
                        && view.v >= f.bbox.y
                        && view.v <= f.bbox.y + f.bbox.h;
                    (i, d, inside)
                })
                .filter(|(_, d, inside)| *inside || *d < 0.7 * view.face_px + 4.0)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let b = &mut self.bins[bin.0][bin.1];
            b.trials += 1;
            let outcome = match best {
                None => FaceOutcome::NotDetected,
                Some((i, _, _)) => {
                    used[i] = true;
                    b.detected += 1;
                    let f = &faces[i];
                    self.u_err[bin.0].push(f.u - view.u);
                    if view.face_px > 1.0 {
                        self.box_ratio.push(f.bbox.h / view.face_px);
                    }
                    if f.name == person.name {
                        b.correct += 1;
                        FaceOutcome::Correct
                    } else if f.is_known() {
                        b.wrong += 1;
                        FaceOutcome::Wrong
                    } else {
                        FaceOutcome::Unknown
                    }
                }
            };
            if let Some((lb, lo)) = self.last.get(&person.id) {
                if *lb == bin {
                    self.pairs += 1;
                    self.pair_bins.push(bin);
                    if *lo == outcome {
                        self.repeats += 1;
                    }
                }
            }
            self.last.insert(person.id, (bin, outcome));
        }
        self.false_detections += used.iter().filter(|u| !**u).count() as u64;
    }

    /// The model parameters and a readable report of what was measured.
    pub fn params(&mut self, source: String) -> (FaceModelParams, String) {
        let mut p = self.template.clone();
        let (nd, ny) = (p.distance_edges_m.len(), p.yaw_edges_deg.len());
        let mut report = String::new();
        let _ = writeln!(
            report,
            "{} images, {} false detections; trials per bin (distance rows x yaw columns):",
            self.frames, self.false_detections
        );
        let rate = |b: &Bin| {
            (
                b.detected as f64 / b.trials.max(1) as f64,
                b.correct as f64 / b.detected.max(1) as f64,
                b.wrong as f64 / b.detected.max(1) as f64,
            )
        };
        let mut borrowed = 0;
        for i in 0..nd {
            for j in 0..ny {
                let b = &self.bins[i][j];
                let src = if b.trials >= MIN_SAMPLES {
                    Some(b.clone())
                } else {
                    // Nearest measured bin: same distance, nearest yaw; else same yaw, nearest distance.
                    let same_d = (0..ny)
                        .filter(|&k| self.bins[i][k].trials >= MIN_SAMPLES)
                        .min_by_key(|&k| (k as i64 - j as i64).abs())
                        .map(|k| self.bins[i][k].clone());
                    same_d.or_else(|| {
                        (0..nd)
                            .filter(|&k| self.bins[k][j].trials >= MIN_SAMPLES)
                            .min_by_key(|&k| (k as i64 - i as i64).abs())
                            .map(|k| self.bins[k][j].clone())
                    })
                };
                if b.trials < MIN_SAMPLES {
                    borrowed += 1;
                }
                if let Some(s) = src {
                    let (d, c, w) = rate(&s);
                    p.detect[i][j] = d;
                    p.correct[i][j] = c;
                    p.wrong[i][j] = w.min(1.0 - c);
                }
                p.samples[i][j] = b.trials;
            }
            let e = &self.u_err[i];
            if e.len() >= MIN_SAMPLES as usize {
                let m = e.iter().sum::<f64>() / e.len() as f64;
                p.u_sigma_px[i] =
                    (e.iter().map(|x| (x - m).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
            }
        }
        if !self.box_ratio.is_empty() {
            let mut r = self.box_ratio.clone();
            r.sort_by(f64::total_cmp);
            p.box_scale = r[r.len() / 2];
        }
        p.false_detections_per_frame = self.false_detections as f64 / self.frames.max(1) as f64;
        // Persistence: repeats beyond chance. Chance per pair = sum of squared outcome shares.
        if self.pairs > 0 {
            let mut chance = 0.0;
            for &(i, j) in &self.pair_bins {
                let (d, c, w) = rate(&self.bins[i][j]);
                let probs = [1.0 - d, d * c, d * w, d * (1.0 - c - w).max(0.0)];
                chance += probs.iter().map(|x| x * x).sum::<f64>();
            }
            self.chance = chance / self.pairs as f64;
            let obs = self.repeats as f64 / self.pairs as f64;
            p.persistence = if self.chance < 1.0 {
                ((obs - self.chance) / (1.0 - self.chance)).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        p.source = source;
        p.bound_unmeasured(MIN_SAMPLES);
        for i in 0..nd {
            let _ = write!(report, "  < {:>4.1} m:", p.distance_edges_m[i].min(99.0));
            for j in 0..ny {
                let _ = write!(
                    report,
                    " [n={:>4} det {:.2} ok {:.2} wrong {:.2}]",
                    self.bins[i][j].trials, p.detect[i][j], p.correct[i][j], p.wrong[i][j]
                );
            }
            let _ = writeln!(report, " u sigma {:.1} px", p.u_sigma_px[i]);
        }
        let _ = writeln!(
            report,
            "box scale {:.2}, false detections/frame {:.3}, persistence {:.2} (repeats {:.2} vs chance {:.2}); {borrowed} bins with < {MIN_SAMPLES} trials took a neighbour's values",
            p.box_scale,
            p.false_detections_per_frame,
            p.persistence,
            self.repeats as f64 / self.pairs.max(1) as f64,
            self.chance
        );
        (p, report)
    }
}

impl Default for Tally {
    fn default() -> Self {
        Self::new()
    }
}

/// Run the scenarios (robot driven by the simulator's ground-truth controller so that the views
/// are those of the experiments), recognise every image, and tally.
pub fn calibrate(
    exps: &[String],
    seeds: Vec<u64>,
    seconds: f64,
    camera_rate_hz: f64,
    mut rec: impl RecogniseFaces,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<(FaceModelParams, String)> {
    let mut tally = Tally::new();
    let face_set = std::sync::Arc::new(idtrack_sim::FaceSet::load(
        &idtrack_core::testdata::shared_dir(),
    ));
    for exp in exps {
        for &seed in &seeds {
            let mut sc = Scenario::builtin(exp)?;
            sc.duration_s = seconds.min(sc.duration_s);
            sc.camera.rate_hz = camera_rate_hz;
            let mut sim = Simulator::with_faces(&sc, seed, face_set.clone())?;
            let mut ctl = GroundTruthController::for_scenario(&sc);
            let mut camera: Option<CameraGeometry> = None;
            let mut pending: Option<RgbImage> = None;
            let mut errors = 0u64;
            while !sim.is_done() {
                let msgs = sim.step(&mut Passthrough(&mut ctl));
                for m in &msgs {
                    match m {
                        SensorMessage::CameraInfo { info, .. } => {
                            camera = Some(CameraGeometry::new(*info, sim.camera_mount()))
                        }
                        SensorMessage::Rgb(img) => pending = Some(img.clone()),
                        SensorMessage::GroundTruth(gt) => {
                            if let (Some(img), Some(cam)) = (pending.take(), camera) {
                                match rec.recognise(&img, &cam.info) {
                                    Ok(faces) => tally.add(gt, &cam, &faces),
                                    Err(e) => {
                                        errors += 1;
                                        if errors == 1 {
                                            eprintln!("warning: recognition failed: {e:#}");
                                        }
                                    }
                                }
                            }
                        }
                        _ => {}
                    }
                }
            }
            progress(&format!(
                "{exp} seed {seed}: {} images so far ({errors} failed)",
                tally.frames
            ));
        }
    }
    let source = format!(
        "measured by `idtrack experiments calibrate-faces --exp {} --seeds {} --seconds {seconds} --camera-rate {camera_rate_hz}` on {} simulator images",
        exps.join(","),
        seeds.len(),
        tally.frames
    );
    let (mut p, report) = tally.params(source);
    p.persistence_interval_s = 1.0 / camera_rate_hz;
    Ok((p, report))
}

struct Passthrough<'a>(&'a mut GroundTruthController);
impl Controller for Passthrough<'_> {
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        self.0.on_message(input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face_model::FaceModel;
    use idtrack_core::{GroundTruthFrame, GroundTruthPerson, Pose2D, Stamp};

    /// Calibrating against the statistical model itself must give back its own parameters.
    #[test]
    fn recovers_the_model_it_measures() {
        let cam = crate::face_model::tests::cam();
        let mut truth = FaceModelParams::placeholder();
        truth.persistence = 0.0;
        truth.false_detections_per_frame = 0.0;
        let mut model = FaceModel::new(truth.clone(), 3);
        let gallery = vec!["a".to_string(), "b".to_string()];
        let mut tally = Tally::new();
        for k in 0..6000 {
            // A person 2-3 m away, facing the robot, moving sideways.
            let x = 2.3 + 0.4 * ((k as f64) * 0.01).sin();
            let gt = GroundTruthFrame {
                stamp: Stamp::from_secs_f64(k as f64 * 0.1),
                robot: Pose2D::default(),
                people: vec![GroundTruthPerson {
                    id: 0,
                    name: "a".into(),
                    x,
                    y: 0.2,
                    z: 1.7,
                    body_yaw: std::f64::consts::PI,
                    head_yaw: std::f64::consts::PI,
                    visible_to_laser: true,
                    visible_to_camera: true,
                    face_visible: true,
                }],
            };
            let faces = model.observe(gt.stamp, &gt, &cam, &gallery);
            tally.add(&gt, &cam, &faces);
        }
        let (p, report) = tally.params("test".into());
        let (i, j) = truth.bin(2.3, 0.0);
        assert!(p.samples[i][j] > 1000, "{report}");
        assert!(
            (p.detect[i][j] - truth.detect[i][j]).abs() < 0.03,
            "{report}"
        );
        assert!(
            (p.correct[i][j] - truth.correct[i][j]).abs() < 0.03,
            "{report}"
        );
        assert!((p.box_scale - 1.0).abs() < 0.05);
        assert!(p.persistence < 0.1, "{report}");
        p.validate().unwrap();
    }
}
