//! Face-to-track assignment: which track, if any, each recognised face of one image belongs to.
//!
//! A pair (face, track) is allowed only inside the track's angular gate ([`ImprovedFusion::gate_rad`],
//! narrower with range), only if the range the face box's height implies agrees with the track's
//! within `face_size_tolerance` (`use_face_size`), and only if the track's head is not hidden
//! behind a nearer track at that heading (`occlusion_check`). Its cost is the squared heading
//! difference in units of the gate, plus `face_size_weight` times the squared log range ratio in
//! units of its tolerance. With `assignment` a minimum-cost assignment gives each face at most one
//! track and each track at most one face; without it each track takes its cheapest face, as
//! SNNTS does.

use super::ImprovedFusion;
use crate::geometry::{head_height, CameraGeometry};
use idtrack_core::{wrap_angle, FaceObservation, Stamp, Track};

impl ImprovedFusion {
    /// Assign recognised faces seen at `stamp` to `tracks` (their states at that stamp) and add
    /// their evidence. Returns which faces were assigned.
    pub(super) fn assign_faces(
        &mut self,
        stamp: Stamp,
        known: &[&FaceObservation],
        camera: &CameraGeometry,
        tracks: &[Track],
    ) -> Vec<bool> {
        if tracks.is_empty() {
            return vec![false; known.len()];
        }
        let geo: Vec<(f64, f64)> = tracks
            .iter()
            .map(|t| {
                (
                    camera.point_heading(t.x, t.y, head_height(t.z)),
                    camera.range(t.x, t.y),
                )
            })
            .collect();
        // Tracks whose head is hidden behind a nearer one.
        let hidden: Vec<bool> = (0..tracks.len())
            .map(|i| {
                self.cfg.occlusion_check
                    && (0..tracks.len()).any(|j| {
                        j != i && geo[j].1 + 0.3 < geo[i].1 && {
                            let half = (self.cfg.head_half_width_m / geo[j].1).atan()
                                + (self.cfg.head_half_width_m / geo[i].1).atan();
                            wrap_angle(geo[i].0 - geo[j].0).abs() < half * 0.8
                        }
                    })
            })
            .collect();
        const FORBIDDEN: f64 = 1e6;
        let (nr, nc) = (known.len(), tracks.len());
        let mut cost = vec![FORBIDDEN; nr * nc];
        let ln_tol = self.cfg.face_size_tolerance.ln();
        for (i, f) in known.iter().enumerate() {
            let theta_f = camera.column_heading(f.u);
            for (j, &(theta_p, range)) in geo.iter().enumerate() {
                let gate = self.gate_rad(range);
                let d = wrap_angle(theta_p - theta_f).abs();
                if d > gate {
                    continue;
                }
                let mut c = (d / gate).powi(2);
                if self.cfg.use_face_size && f.bbox.h.is_finite() && f.bbox.h > 1.0 {
                    let face_range = camera.info.fy * self.cfg.face_size_m / f.bbox.h;
                    let lr = (face_range / range.max(0.1)).ln();
                    if lr.abs() > ln_tol {
                        self.stats.rejected_by_size += 1;
                        continue;
                    }
                    c += self.cfg.face_size_weight * (lr / ln_tol).powi(2);
                }
                if hidden[j] {
                    self.stats.rejected_by_occlusion += 1;
                    continue;
                }
                cost[i * nc + j] = c;
            }
        }
        let (rows, cols) = if self.cfg.assignment {
            match lsap::solve(nr, nc, &cost, false) {
                Ok(rc) => rc,
                Err(_) => return vec![false; nr],
            }
        } else {
            // Ablation: each track takes its nearest gated face, as SNNTS does.
            (0..nc)
                .filter_map(|c| {
                    (0..nr)
                        .min_by(|&a, &b| cost[a * nc + c].total_cmp(&cost[b * nc + c]))
                        .map(|r| (r, c))
                })
                .unzip()
        };
        let mut taken = vec![false; nr];
        for (r, c) in rows.into_iter().zip(cols) {
            let k = cost[r * nc + c];
            if k >= FORBIDDEN {
                continue;
            }
            taken[r] = true;
            let name = known[r].name.clone();
            let id = tracks[c].id;
            // Closer matches count more (1 at the centre of the gate, 0.5 at its edge).
            let w = self.cfg.evidence_per_face * (1.0 - 0.5 * k.min(1.0));
            self.add_face(stamp, name, &tracks[c], w);
            self.face_named.insert(id);
            self.settle(id);
        }
        taken
    }

    /// Angular gate at a range from the camera: `atan(lateral_tolerance_m / range)`, clamped to
    /// `[min_gate_deg, max_gate_deg]`, radians.
    pub fn gate_rad(&self, range_m: f64) -> f64 {
        let g = (self.cfg.lateral_tolerance_m / range_m.max(0.05)).atan();
        g.clamp(
            self.cfg.min_gate_deg.to_radians(),
            self.cfg.max_gate_deg.to_radians(),
        )
    }
}
