//! Data association: which detection updates which predicted track. A gated cost per pair
//! ([`TrackDistance`], squared Mahalanobis by default), then greedy nearest neighbour (the paper's)
//! or a minimum-cost assignment (global nearest neighbour).

use idtrack_core::PersonDetection;
use nalgebra::{Matrix2, Point2, Vector2};
use serde::{Deserialize, Serialize};

/// Data association method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssociationMethod {
    /// Greedy nearest neighbour: cheapest pair first (the paper's / SPENCER's default).
    #[default]
    Greedy,
    /// Global nearest neighbour: minimum total cost assignment (Hungarian / Jonker-Volgenant).
    Hungarian,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AssociationConfig {
    pub method: AssociationMethod,
    /// Gate on the squared Mahalanobis distance (9.21 = chi-square 99% with 2 degrees of freedom).
    pub gate_mahalanobis_sq: f64,
    /// Hard Euclidean gate, metres, so that a long-coasting track with a big covariance does not
    /// grab detections far away.
    pub max_distance: f64,
}

impl Default for AssociationConfig {
    fn default() -> Self {
        AssociationConfig {
            method: AssociationMethod::Greedy,
            gate_mahalanobis_sq: 9.21,
            max_distance: 1.0,
        }
    }
}

/// What a distance function sees of a track: its predicted state (odometry frame).
#[derive(Debug, Clone, Copy)]
pub struct TrackView {
    pub id: u64,
    pub position: Point2<f64>,
    pub velocity: Vector2<f64>,
    /// Predicted position covariance.
    pub covariance: Matrix2<f64>,
    pub confirmed: bool,
}

/// A swappable association cost (as norfair's distance functions): `None` when outside the gate.
/// `measurement_var` is the variance of the detection's position noise, m^2.
pub trait TrackDistance: Send + Sync {
    fn cost(&self, track: &TrackView, det: &PersonDetection, measurement_var: f64) -> Option<f64>;
}

/// Squared Mahalanobis distance with the innovation covariance, gated (the default).
#[derive(Debug, Clone, Copy)]
pub struct MahalanobisDistance {
    pub gate_sq: f64,
    pub max_distance: f64,
}

impl TrackDistance for MahalanobisDistance {
    fn cost(&self, t: &TrackView, d: &PersonDetection, var: f64) -> Option<f64> {
        let nu = Vector2::new(d.x - t.position.x, d.y - t.position.y);
        if nu.norm() > self.max_distance {
            return None;
        }
        let s = t.covariance + Matrix2::identity() * var;
        let m = nu.dot(&(s.try_inverse()? * nu));
        (m <= self.gate_sq).then_some(m)
    }
}

/// Plain Euclidean distance with a gate, metres.
#[derive(Debug, Clone, Copy)]
pub struct EuclideanDistance {
    pub gate: f64,
}

impl TrackDistance for EuclideanDistance {
    fn cost(&self, t: &TrackView, d: &PersonDetection, _var: f64) -> Option<f64> {
        let e = (d.x - t.position.x).hypot(d.y - t.position.y);
        (e <= self.gate).then_some(e)
    }
}

/// A detection in the odometry frame, with the variance of its position and how many legs it was
/// seen with (0: depth only).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Measurement {
    pub det: PersonDetection,
    pub var: f64,
    pub legs: u8,
}

/// The detection (index into `dets`) of each track, or `None`; and which detections were taken.
/// Confirmed tracks choose first, so a tentative track cannot steal a person's detection.
pub(crate) fn associate(
    tracks: &[TrackView],
    dets: &[Measurement],
    distance: &dyn TrackDistance,
    method: AssociationMethod,
) -> (Vec<Option<usize>>, Vec<bool>) {
    let mut det_used = vec![false; dets.len()];
    let mut assignment: Vec<Option<usize>> = vec![None; tracks.len()];
    for pass_confirmed in [true, false] {
        let ti: Vec<usize> = (0..tracks.len())
            .filter(|&i| tracks[i].confirmed == pass_confirmed)
            .collect();
        let di: Vec<usize> = (0..dets.len()).filter(|&j| !det_used[j]).collect();
        let mut costs: Vec<Option<f64>> = Vec::with_capacity(ti.len() * di.len());
        for &i in &ti {
            for &j in &di {
                costs.push(distance.cost(&tracks[i], &dets[j].det, dets[j].var));
            }
        }
        let pairs = match method {
            AssociationMethod::Greedy => greedy(&costs, ti.len(), di.len()),
            AssociationMethod::Hungarian => hungarian(&costs, ti.len(), di.len()),
        };
        for (a, b) in pairs {
            assignment[ti[a]] = Some(di[b]);
            det_used[di[b]] = true;
        }
    }
    (assignment, det_used)
}

/// The weak detection (index into `weak`) of each track listed in `candidates`, greedily, within
/// the gate and `max_distance` metres of the prediction. One entry per track of `tracks`.
pub(crate) fn associate_weak(
    tracks: &[TrackView],
    candidates: &[usize],
    weak: &[Measurement],
    distance: &dyn TrackDistance,
    max_distance: f64,
) -> Vec<Option<usize>> {
    let mut out: Vec<Option<usize>> = vec![None; tracks.len()];
    let mut costs: Vec<Option<f64>> = Vec::with_capacity(candidates.len() * weak.len());
    for &i in candidates {
        let v = &tracks[i];
        for w in weak {
            let near = (w.det.x - v.position.x).hypot(w.det.y - v.position.y) <= max_distance;
            costs.push(distance.cost(v, &w.det, w.var).filter(|_| near));
        }
    }
    for (a, b) in greedy(&costs, candidates.len(), weak.len()) {
        out[candidates[a]] = Some(b);
    }
    out
}

/// Cheapest gated pair first. `costs` is row-major, `nt` tracks by `nd` detections.
fn greedy(costs: &[Option<f64>], nt: usize, nd: usize) -> Vec<(usize, usize)> {
    let mut c: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..nt {
        for j in 0..nd {
            if let Some(v) = costs[i * nd + j] {
                c.push((v, i, j));
            }
        }
    }
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut tu, mut du) = (vec![false; nt], vec![false; nd]);
    let mut out = Vec::new();
    for (_, i, j) in c {
        if !tu[i] && !du[j] {
            tu[i] = true;
            du[j] = true;
            out.push((i, j));
        }
    }
    out
}

/// Minimum-cost assignment over gated pairs; pairs outside the gate get a prohibitive cost and are
/// dropped from the answer.
fn hungarian(costs: &[Option<f64>], nt: usize, nd: usize) -> Vec<(usize, usize)> {
    if nt == 0 || nd == 0 || costs.iter().all(|c| c.is_none()) {
        return vec![];
    }
    let big = costs
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max(b))
        .mul_add(2.0, 1.0)
        * (nt.max(nd) as f64 + 1.0);
    let m: Vec<f64> = costs.iter().map(|c| c.unwrap_or(big)).collect();
    match lsap::solve(nt, nd, &m, false) {
        Ok((rows, cols)) => rows
            .into_iter()
            .zip(cols)
            .filter(|&(i, j)| costs[i * nd + j].is_some())
            .collect(),
        Err(_) => greedy(costs, nt, nd),
    }
}
