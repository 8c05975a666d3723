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

use crate::face_model::{forget_hidden, BinnedView, FaceModelParams, FaceOutcome, EPISODE_LAG_S};
use crate::runner::{run_seed, RunSettings, SimFaceSource};
use crate::Method;
use idtrack_core::{FaceObservation, GroundTruthFrame, RgbImage, RunMessage, SensorMessage};
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::FaceSource;
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write;
use std::rc::Rc;

/// Bins with fewer trials borrow from neighbours.
pub const MIN_SAMPLES: u64 = 8;

/// A person with fewer trials (in measured bins) gets no ratio of their own (1).
pub const MIN_IDENTITY_TRIALS: u64 = 30;

/// Rates per bin and ratios per identity such that rate[b] * ratio[n] reproduces both the bins'
/// and the identities' totals (iterative proportional fitting of `successes[n][b]` out of
/// `trials[n][b]`; flattened bins). Identities with fewer than [`MIN_IDENTITY_TRIALS`] keep 1;
/// the ratios are normalised to a trial-weighted mean of 1.
fn fit_identity(successes: &[Vec<u64>], trials: &[Vec<u64>]) -> (Vec<f64>, Vec<f64>) {
    let nb = trials.first().map_or(0, |t| t.len());
    let fitted: Vec<bool> = trials
        .iter()
        .map(|t| t.iter().sum::<u64>() >= MIN_IDENTITY_TRIALS)
        .collect();
    // Each bin's rate given the ratios.
    let rates = |ratio: &[f64]| -> Vec<f64> {
        (0..nb)
            .map(|b| {
                let num: u64 = successes.iter().map(|x| x[b]).sum();
                let den: f64 = trials.iter().zip(ratio).map(|(t, q)| t[b] as f64 * q).sum();
                if den > 0.0 {
                    num as f64 / den
                } else {
                    0.0
                }
            })
            .collect()
    };
    let all: u64 = trials.iter().flatten().sum();
    let mut ratio = vec![1.0; trials.len()];
    for _ in 0..100 {
        let rate = rates(&ratio);
        for n in (0..trials.len()).filter(|&n| fitted[n]) {
            let num: u64 = successes[n].iter().sum();
            let den: f64 = (0..nb).map(|b| trials[n][b] as f64 * rate[b]).sum();
            ratio[n] = if den > 0.0 { num as f64 / den } else { 1.0 };
        }
        let mean: f64 = trials
            .iter()
            .zip(&ratio)
            .map(|(t, q)| t.iter().sum::<u64>() as f64 * q)
            .sum::<f64>()
            / all.max(1) as f64;
        if mean > 0.0 {
            ratio.iter_mut().for_each(|q| *q /= mean);
        }
    }
    (rates(&ratio), ratio)
}

#[derive(Default, Clone)]
struct Bin {
    trials: u64,
    detected: u64,
    correct: u64,
    wrong: u64,
}

/// Which recognised face (index into `faces`) belongs to each visible face in `views`, in order:
/// the unused face whose box contains the projected head centre, or whose centre lies within
/// 0.7 face heights (+ 4 px) of it, nearest first. The rest of `faces` matched nobody (the
/// calibration's false detections).
pub fn match_faces(views: &[BinnedView], faces: &[FaceObservation]) -> Vec<Option<usize>> {
    let mut used = vec![false; faces.len()];
    views
        .iter()
        .map(|BinnedView { view, .. }| {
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
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _, _)| i);
            if let Some(i) = best {
                used[i] = true;
            }
            best
        })
        .collect()
}

/// One detected face: for the box centre's column model.
#[derive(Clone, Copy)]
struct Det {
    dbin: usize,
    /// Box centre column minus the projected head centre's, pixels.
    u_err: f64,
    surface_shift_px: f64,
}

/// One trial kept for the episode estimate.
#[derive(Clone, Copy)]
struct Trial {
    t: f64,
    bin: (usize, usize),
    outcome: FaceOutcome,
}

/// A person's last trial: bin, outcome, index of its detection in `Tally::dets`.
type LastTrial = ((usize, usize), FaceOutcome, Option<usize>);

/// Counts gathered from images; turned into parameters by [`Tally::params`].
pub struct Tally {
    template: FaceModelParams,
    bins: Vec<Vec<Bin>>,
    /// The same counts per identity (ground-truth name).
    by_name: std::collections::BTreeMap<String, Vec<Vec<Bin>>>,
    dets: Vec<Det>,
    /// Indices into `dets` of one person's detections in two consecutive images.
    det_pairs: Vec<(usize, usize)>,
    box_ratio: Vec<f64>,
    frames: u64,
    false_detections: u64,
    /// Per person: last (bin, outcome, index of its detection in `dets`) and the current
    /// episode's trials (a face coming into view starts an episode).
    last: HashMap<u32, LastTrial>,
    episode: HashMap<u32, Vec<Trial>>,
    /// Ended episodes.
    episodes: Vec<Vec<Trial>>,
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
            by_name: Default::default(),
            dets: Vec::new(),
            det_pairs: Vec::new(),
            episode: HashMap::new(),
            episodes: Vec::new(),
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
        let views = self.template.visible_faces(gt, camera);
        let matched = match_faces(&views, faces);
        forget_hidden(&mut self.last, gt, &views);
        // Episodes of faces no longer in view end.
        let ended: Vec<u32> = self
            .episode
            .keys()
            .filter(|id| !self.last.contains_key(id))
            .copied()
            .collect();
        for id in ended {
            if let Some(e) = self.episode.remove(&id) {
                self.episodes.push(e);
            }
        }
        for (&BinnedView { person, view, bin }, best) in views.iter().zip(&matched) {
            let person = &gt.people[person];
            let b = &mut self.bins[bin.0][bin.1];
            b.trials += 1;
            let mut det = None;
            let outcome = match *best {
                None => FaceOutcome::NotDetected,
                Some(i) => {
                    b.detected += 1;
                    let f = &faces[i];
                    det = Some(self.dets.len());
                    self.dets.push(Det {
                        dbin: bin.0,
                        u_err: f.u - view.u,
                        surface_shift_px: view.surface_shift_px,
                    });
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
            let (nd, ny) = (self.bins.len(), self.bins[0].len());
            let nb = &mut self
                .by_name
                .entry(person.name.clone())
                .or_insert_with(|| vec![vec![Bin::default(); ny]; nd])[bin.0][bin.1];
            nb.trials += 1;
            nb.detected += u64::from(outcome != FaceOutcome::NotDetected);
            nb.correct += u64::from(outcome == FaceOutcome::Correct);
            nb.wrong += u64::from(outcome == FaceOutcome::Wrong);
            if let Some((lb, lo, ld)) = self.last.get(&person.id) {
                if *lb == bin {
                    self.pairs += 1;
                    self.pair_bins.push(bin);
                    if *lo == outcome {
                        self.repeats += 1;
                    }
                }
                if let (Some(a), Some(b)) = (*ld, det) {
                    self.det_pairs.push((a, b));
                }
            }
            self.last.insert(person.id, (bin, outcome, det));
            self.episode.entry(person.id).or_default().push(Trial {
                t: gt.stamp.secs_f64(),
                bin,
                outcome,
            });
        }
        self.false_detections += (faces.len() - matched.iter().flatten().count()) as u64;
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
        // Rates of the measured bins with a ratio per identity (the networks name some people's
        // photos better than others): detection out of trials, correct out of detections.
        let names: Vec<String> = self.by_name.keys().cloned().collect();
        let measured = |b: &Bin| b.trials >= MIN_SAMPLES;
        let flat = |f: &dyn Fn(&Bin) -> u64| -> Vec<Vec<u64>> {
            names
                .iter()
                .map(|n| {
                    self.by_name[n]
                        .iter()
                        .zip(&self.bins)
                        .flat_map(|(rn, rb)| {
                            rn.iter()
                                .zip(rb)
                                .map(|(x, b)| if measured(b) { f(x) } else { 0 })
                        })
                        .collect()
                })
                .collect()
        };
        let (fit_d, ratio_d) = fit_identity(&flat(&|b| b.detected), &flat(&|b| b.trials));
        let (fit_c, ratio_c) = fit_identity(&flat(&|b| b.correct), &flat(&|b| b.detected));
        p.identity_detect_ratio = names.iter().cloned().zip(ratio_d).collect();
        p.identity_correct_ratio = names.iter().cloned().zip(ratio_c).collect();
        let mut borrowed = 0;
        for i in 0..nd {
            for j in 0..ny {
                let b = &self.bins[i][j];
                let src = if b.trials >= MIN_SAMPLES {
                    Some((i, j))
                } else {
                    // Nearest measured bin: same distance, nearest yaw; else same yaw, nearest distance.
                    let same_d = (0..ny)
                        .filter(|&k| self.bins[i][k].trials >= MIN_SAMPLES)
                        .min_by_key(|&k| (k as i64 - j as i64).abs())
                        .map(|k| (i, k));
                    same_d.or_else(|| {
                        (0..nd)
                            .filter(|&k| self.bins[k][j].trials >= MIN_SAMPLES)
                            .min_by_key(|&k| (k as i64 - i as i64).abs())
                            .map(|k| (k, j))
                    })
                };
                if b.trials < MIN_SAMPLES {
                    borrowed += 1;
                }
                if let Some((si, sj)) = src {
                    let (_, _, w) = rate(&self.bins[si][sj]);
                    let c = fit_c[si * ny + sj].min(1.0);
                    p.detect[i][j] = fit_d[si * ny + sj].min(1.0);
                    p.correct[i][j] = c;
                    p.wrong[i][j] = w.min(1.0 - c);
                }
                p.samples[i][j] = b.trials;
            }
        }
        // Box centre column: the share explained by the face surface's shift (least squares
        // through the origin), then the spread of the rest per distance bin and its correlation
        // between consecutive images of one person.
        let (sxy, sxx) = self.dets.iter().fold((0.0, 0.0), |a, d| {
            (
                a.0 + d.u_err * d.surface_shift_px,
                a.1 + d.surface_shift_px.powi(2),
            )
        });
        if self.dets.len() >= MIN_SAMPLES as usize && sxx > 1.0 {
            p.u_surface_gain = (sxy / sxx).clamp(-3.0, 3.0);
        }
        let residual = |d: &Det| d.u_err - p.u_surface_gain * d.surface_shift_px;
        let mut mean = vec![0.0; nd];
        for (i, m) in mean.iter_mut().enumerate() {
            let e: Vec<f64> = self
                .dets
                .iter()
                .filter(|d| d.dbin == i)
                .map(residual)
                .collect();
            if e.len() >= MIN_SAMPLES as usize {
                *m = e.iter().sum::<f64>() / e.len() as f64;
                p.u_sigma_px[i] =
                    (e.iter().map(|x| (x - *m).powi(2)).sum::<f64>() / e.len() as f64).sqrt();
            }
        }
        let z = |d: &Det| (residual(d) - mean[d.dbin]) / p.u_sigma_px[d.dbin].max(1e-6);
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for &(a, b) in &self.det_pairs {
            let (za, zb) = (z(&self.dets[a]), z(&self.dets[b]));
            sab += za * zb;
            saa += za * za;
            sbb += zb * zb;
        }
        if self.det_pairs.len() >= MIN_SAMPLES as usize && saa > 0.0 && sbb > 0.0 {
            p.u_corr = (sab / (saa * sbb).sqrt()).clamp(0.0, 0.99);
        }
        if !self.box_ratio.is_empty() {
            let mut r = self.box_ratio.clone();
            r.sort_by(f64::total_cmp);
            p.box_scale = r[r.len() / 2];
        }
        p.false_detections_per_frame = self.false_detections as f64 / self.frames.max(1) as f64;
        // Repeats beyond chance; chance per pair = sum of squared outcome shares of the bin.
        let chance_of = |(i, j): (usize, usize)| {
            let (d, c, w) = rate(&self.bins[i][j]);
            let probs = [1.0 - d, d * c, d * w, d * (1.0 - c - w).max(0.0)];
            probs.iter().map(|x| x * x).sum::<f64>()
        };
        let excess = |obs: f64, chance: f64| {
            if chance < 1.0 {
                ((obs - chance) / (1.0 - chance)).clamp(0.0, 1.0)
            } else {
                0.0
            }
        };
        // The episode's share: an image and the first image of the same episode at least
        // EPISODE_LAG_S later, in the same bin, repeat beyond chance with probability
        // episode_weight^2 (both on the episode's draws). One partner per image, so that an
        // episode counts in proportion to its length (all pairs would let one long, still
        // episode dominate).
        let mut episodes = self.episodes.clone();
        episodes.extend(self.episode.values().cloned());
        let (mut far_pairs, mut far_repeats, mut far_chance) = (0u64, 0u64, 0.0);
        for e in &episodes {
            for (a, ta) in e.iter().enumerate() {
                let later = e[a + 1..].iter().find(|tb| tb.t - ta.t >= EPISODE_LAG_S);
                if let Some(tb) = later.filter(|tb| tb.bin == ta.bin) {
                    far_pairs += 1;
                    far_repeats += u64::from(tb.outcome == ta.outcome);
                    far_chance += chance_of(ta.bin);
                }
            }
        }
        let w2 = if far_pairs >= MIN_SAMPLES {
            excess(
                far_repeats as f64 / far_pairs as f64,
                far_chance / far_pairs as f64,
            )
        } else {
            0.0
        };
        p.episode_weight = w2.sqrt();
        // Consecutive images share their draws with probability persistence + (1 - persistence)
        // * episode_weight^2.
        if self.pairs > 0 {
            let chance: f64 = self.pair_bins.iter().map(|b| chance_of(*b)).sum();
            self.chance = chance / self.pairs as f64;
            let e1 = excess(self.repeats as f64 / self.pairs as f64, self.chance);
            p.persistence = if w2 < 1.0 {
                ((e1 - w2) / (1.0 - w2)).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        p.source = source;
        p.bound_unmeasured(MIN_SAMPLES);
        for n in &names {
            let t: u64 = self.by_name[n].iter().flatten().map(|b| b.trials).sum();
            let _ = writeln!(
                report,
                "  identity {n}: {t} trials, detect x {:.2}, correct x {:.2}",
                p.identity_detect_ratio[n], p.identity_correct_ratio[n]
            );
        }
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
            "box scale {:.2}, false detections/frame {:.3}, persistence {:.2} (repeats {:.2} vs chance {:.2}), episode weight {:.2} ({far_pairs} same-bin image pairs of one episode {EPISODE_LAG_S} s apart: repeats {:.2} vs chance {:.2}); column: {:.2} x face-surface shift, noise correlation {:.2} between consecutive images ({} pairs); {borrowed} bins with < {MIN_SAMPLES} trials took a neighbour's values",
            p.box_scale,
            p.false_detections_per_frame,
            p.persistence,
            self.repeats as f64 / self.pairs.max(1) as f64,
            self.chance,
            p.episode_weight,
            far_repeats as f64 / far_pairs.max(1) as f64,
            far_chance / far_pairs.max(1) as f64,
            p.u_surface_gain,
            p.u_corr,
            self.det_pairs.len()
        );
        (p, report)
    }
}

impl Default for Tally {
    fn default() -> Self {
        Self::new()
    }
}

/// Recognises with a shared recogniser and tallies every image (the face source of a closed-loop
/// calibration run: the method drives on the real faces, as `--faces real` does).
struct TallySource {
    rec: Rc<RefCell<dyn FaceSource>>,
    tally: Rc<RefCell<Tally>>,
    errors: u64,
}

impl SimFaceSource for TallySource {
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        match self.rec.borrow_mut().faces(img, camera) {
            Ok(f) => {
                self.tally.borrow_mut().add(gt, camera, &f);
                f
            }
            Err(e) => {
                self.errors += 1;
                if self.errors == 1 {
                    eprintln!("warning: recognition failed (image not tallied): {e:#}");
                }
                Vec::new()
            }
        }
    }
    fn describe(&self) -> String {
        "real networks, tallied".into()
    }
}

/// Run the scenarios, recognise every image, and tally. `drive` empty: the robot is driven by
/// the simulator's ground-truth controller (views like the experiments' but independent of any
/// method); else each following experiment runs in closed loop once per method in `drive`, the
/// method's follower driving on the real faces (the views `--faces real` gives), and the
/// stationary ones once.
pub fn calibrate(
    exps: &[String],
    seeds: Vec<u64>,
    seconds: f64,
    camera_rate_hz: f64,
    drive: &[Method],
    rec: impl FaceSource + 'static,
    progress: &mut dyn FnMut(&str),
) -> anyhow::Result<(FaceModelParams, String)> {
    let tally = Rc::new(RefCell::new(Tally::new()));
    let rec: Rc<RefCell<dyn FaceSource>> = Rc::new(RefCell::new(rec));
    let face_set = std::sync::Arc::new(idtrack_sim::FaceSet::embedded()?);
    if !drive.is_empty() {
        let settings = RunSettings {
            duration_s: Some(seconds),
            camera_rate_hz: Some(camera_rate_hz),
            methods: drive.to_vec(),
        };
        for exp in exps {
            for &seed in &seeds {
                let mut make = |_seed: u64| -> anyhow::Result<Box<dyn SimFaceSource>> {
                    Ok(Box::new(TallySource {
                        rec: rec.clone(),
                        tally: tally.clone(),
                        errors: 0,
                    }))
                };
                run_seed(exp, seed, &settings, &mut make, &face_set, &mut |_| {})?;
                progress(&format!(
                    "{exp} seed {seed} (closed loop: {}): {} images so far",
                    drive.iter().map(|m| m.key()).collect::<Vec<_>>().join(","),
                    tally.borrow().frames
                ));
            }
        }
    }
    let mut tally = tally.borrow_mut();
    let mut rec = rec.borrow_mut();
    for exp in exps.iter().filter(|_| drive.is_empty()) {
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
                let msgs = sim.step(&mut ctl);
                for m in &msgs {
                    match m {
                        RunMessage::Sensor(SensorMessage::CameraInfo { info, .. }) => {
                            camera = Some(CameraGeometry::new(*info, sim.camera_mount()))
                        }
                        RunMessage::Sensor(SensorMessage::Rgb(img)) => pending = Some(img.clone()),
                        RunMessage::GroundTruth(gt) => {
                            if let (Some(img), Some(cam)) = (pending.take(), camera) {
                                match rec.faces(&img, &cam) {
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
        "measured on {} simulator images: {} seeds {:?}, {seconds} s, camera {camera_rate_hz} Hz, robot driven by {}",
        tally.frames,
        exps.join(","),
        seeds,
        if drive.is_empty() {
            "the ground-truth controller".to_string()
        } else {
            format!(
                "the experiments' follower on real faces ({})",
                drive.iter().map(|m| m.key()).collect::<Vec<_>>().join(",")
            )
        }
    );
    let (mut p, report) = tally.params(source);
    p.persistence_interval_s = 1.0 / camera_rate_hz;
    Ok((p, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face_model::FaceModel;
    use idtrack_core::{GroundTruthFrame, GroundTruthPerson, Pose2D, Stamp};

    /// A person at `(x, y)`, 1.7 m tall, body and head at `yaw` (pi: facing the robot).
    fn person(
        id: u32,
        name: &str,
        x: f64,
        y: f64,
        yaw: f64,
        face_visible: bool,
    ) -> GroundTruthPerson {
        GroundTruthPerson {
            id,
            name: name.into(),
            x,
            y,
            z: 1.7,
            body_yaw: yaw,
            head_yaw: yaw,
            visible_to_laser: true,
            visible_to_camera: true,
            face_visible,
        }
    }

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
                people: vec![person(0, "a", x, 0.2, std::f64::consts::PI, true)],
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

    /// `n` images at 10 Hz of one person 2.3 m ahead whose head turns +-29 deg (`turning`) or
    /// faces the robot, hidden for one image in every 100 (episodes of 10 s), through `model`.
    fn measure_one_person(
        model: &mut FaceModel,
        n: u64,
        turning: bool,
    ) -> (FaceModelParams, String) {
        let cam = crate::face_model::tests::cam();
        let gallery = vec!["a".to_string(), "b".to_string()];
        let mut tally = Tally::new();
        for k in 0..n {
            let t = k as f64 * 0.1;
            let yaw = std::f64::consts::PI + if turning { 0.5 * (t * 0.3).sin() } else { 0.0 };
            let gt = GroundTruthFrame {
                stamp: Stamp::from_secs_f64(t),
                robot: Pose2D::default(),
                people: vec![person(0, "a", 2.3, 0.1, yaw, k % 100 != 0)],
            };
            let faces = model.observe(gt.stamp, &gt, &cam, &gallery);
            tally.add(&gt, &cam, &faces);
        }
        tally.params("test".into())
    }

    /// Two people in the same bins, one whose faces the recogniser names half as often and
    /// detects 0.7 times as often: the tally's bin rates times its identity ratios give each
    /// person's rates back.
    #[test]
    fn recovers_identity_ratios() {
        let cam = crate::face_model::tests::cam();
        let mut truth = FaceModelParams::placeholder();
        truth.false_detections_per_frame = 0.0;
        truth.persistence = 0.0;
        truth.detect = vec![vec![0.9; 4]; 6];
        truth.correct = vec![vec![0.8; 4]; 6];
        truth.wrong = vec![vec![0.0; 4]; 6];
        truth.identity_detect_ratio = [("a".to_string(), 0.7)].into();
        truth.identity_correct_ratio = [("a".to_string(), 0.5)].into();
        let mut model = FaceModel::new(truth.clone(), 7);
        let gallery = vec!["a".to_string(), "b".to_string()];
        let mut tally = Tally::new();
        let facing =
            |id: u32, name: &str, y: f64| person(id, name, 2.3, y, std::f64::consts::PI, true);
        for k in 0..20000 {
            // Hidden every other image: each image a new episode, independent outcomes.
            let people = if k % 2 == 0 {
                vec![facing(0, "a", 0.4), facing(1, "b", -0.4)]
            } else {
                vec![]
            };
            let gt = GroundTruthFrame {
                stamp: Stamp::from_secs_f64(k as f64 * 0.1),
                robot: Pose2D::default(),
                people,
            };
            let faces = model.observe(gt.stamp, &gt, &cam, &gallery);
            tally.add(&gt, &cam, &faces);
        }
        let (p, report) = tally.params("test".into());
        let (i, j) = truth.bin(2.33, 0.0);
        // (table, ratios, truth for a, truth for b)
        for (rate, ratios, ta, tb) in [
            (p.detect[i][j], &p.identity_detect_ratio, 0.63, 0.9),
            (p.correct[i][j], &p.identity_correct_ratio, 0.4, 0.8),
        ] {
            let (a, b) = (rate * ratios["a"], rate * ratios["b"]);
            assert!(
                (a - ta).abs() < 0.03 && (b - tb).abs() < 0.03,
                "{a} {b}\n{report}"
            );
        }
        p.validate().unwrap();
    }

    /// The time structure: draws kept from image to image (`persistence`), returning to the
    /// episode's own draws (`episode_weight`), the box following the face surface
    /// (`u_surface_gain`) with correlated noise (`u_corr`): the tally measures them back from the
    /// model, and measures none of them from a model without them.
    #[test]
    fn recovers_the_time_structure_it_measures() {
        let mut truth = FaceModelParams::placeholder();
        truth.false_detections_per_frame = 0.0;
        truth.persistence = 0.5;
        truth.persistence_interval_s = 0.1;
        truth.episode_weight = 0.6;
        truth.u_surface_gain = 0.9;
        truth.u_corr = 0.8;
        truth.u_sigma_px = vec![3.0; 6];
        // Rates that make outcomes informative (not all detected-correct).
        truth.detect = vec![vec![0.8; 4]; 6];
        truth.correct = vec![vec![0.6; 4]; 6];
        truth.wrong = vec![vec![0.1; 4]; 6];
        let (p, report) = measure_one_person(&mut FaceModel::new(truth.clone(), 5), 40000, true);
        let (i, j) = truth.bin(2.3, 0.0);
        assert!((p.detect[i][j] - 0.8).abs() < 0.03, "{report}");
        assert!((p.correct[i][j] - 0.6).abs() < 0.03, "{report}");
        assert!((p.wrong[i][j] - 0.1).abs() < 0.03, "{report}");
        assert!((p.episode_weight - 0.6).abs() < 0.06, "{report}");
        assert!((p.persistence - 0.5).abs() < 0.06, "{report}");
        assert!((p.u_surface_gain - 0.9).abs() < 0.05, "{report}");
        assert!((p.u_corr - 0.8).abs() < 0.05, "{report}");
        assert!((p.u_sigma_px[i] - 3.0).abs() < 0.3, "{report}");
        let mut flat = truth;
        flat.persistence = 0.0;
        flat.episode_weight = 0.0;
        flat.u_corr = 0.0;
        let (p, report) = measure_one_person(&mut FaceModel::new(flat, 6), 20000, false);
        assert!(p.episode_weight < 0.15, "{report}");
        assert!(p.persistence < 0.05, "{report}");
        assert!(p.u_corr < 0.05, "{report}");
    }
}
