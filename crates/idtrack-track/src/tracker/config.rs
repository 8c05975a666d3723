//! The tracker's configuration: one nested config per stage, validated as a whole.

use super::{AssociationConfig, KalmanConfig, LifecycleConfig};
use crate::depth::UpperBodyConfig;
use crate::fusion::FusionConfig;
use crate::legs::{LegDetectorConfig, PairingConfig};
use crate::static_map::StaticMapConfig;
use crate::visibility::VisibilityConfig;
use idtrack_core::InputError;
use serde::{Deserialize, Serialize};

/// The tracker's single configuration, one nested config per stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrackerConfig {
    pub legs: LegDetectorConfig,
    pub pairing: PairingConfig,
    pub upper_body: UpperBodyConfig,
    pub fusion: FusionConfig,
    pub kalman: KalmanConfig,
    pub association: AssociationConfig,
    pub lifecycle: LifecycleConfig,
    /// The map of static structure whose legs are dropped.
    pub static_map: StaticMapConfig,
    /// When a coasting track the scan shows empty is withheld.
    pub visibility: VisibilityConfig,
    /// Depth detections are fused with the scan whose stamp is within this many seconds of theirs.
    pub depth_max_age: f64,
}

impl Default for TrackerConfig {
    /// The same as [`TrackerConfig::new`] (so a JSON config with missing fields gets 0.2 s too).
    fn default() -> Self {
        Self::new()
    }
}

impl TrackerConfig {
    /// The defaults, with `depth_max_age` 0.2 s (two 10 Hz scans).
    pub fn new() -> Self {
        TrackerConfig {
            legs: LegDetectorConfig::default(),
            pairing: PairingConfig::default(),
            upper_body: UpperBodyConfig::default(),
            fusion: FusionConfig::default(),
            kalman: KalmanConfig::default(),
            association: AssociationConfig::default(),
            lifecycle: LifecycleConfig::default(),
            static_map: StaticMapConfig::default(),
            visibility: VisibilityConfig::default(),
            depth_max_age: 0.2,
        }
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        self.legs.segment.validate(source)?;
        self.upper_body.validate(source)?;
        self.static_map.validate(source)?;
        self.visibility.validate(source)?;
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(InputError::bad_field(
                    source,
                    name,
                    format!("must be > 0, got {v}"),
                ))
            }
        };
        pos("kalman.accel_std", self.kalman.accel_std)?;
        pos("kalman.laser_std", self.kalman.laser_std)?;
        pos("kalman.single_leg_std", self.kalman.single_leg_std)?;
        pos("kalman.depth_std", self.kalman.depth_std)?;
        pos(
            "kalman.initial_velocity_std",
            self.kalman.initial_velocity_std,
        )?;
        pos(
            "association.gate_mahalanobis_sq",
            self.association.gate_mahalanobis_sq,
        )?;
        pos("association.max_distance", self.association.max_distance)?;
        pos("fusion.gate", self.fusion.gate)?;
        pos(
            "lifecycle.weak_max_distance",
            self.lifecycle.weak_max_distance,
        )?;
        // Probabilities in [0, 1]; distances finite and within what a 2D laser can mean.
        let unit = |name: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(InputError::bad_field(
                    source,
                    name,
                    format!("must be in [0, 1], got {v}"),
                ))
            }
        };
        let metres = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(InputError::bad_field(
                    source,
                    name,
                    format!("must be in [{lo}, {hi}] m, got {v}"),
                ))
            }
        };
        let (lg, pr, lc) = (&self.legs, &self.pairing, &self.lifecycle);
        unit("legs.min_confidence", lg.min_confidence)?;
        metres("legs.max_range", lg.max_range, 0.1, 100.0)?;
        metres("legs.max_segment_width", lg.max_segment_width, 0.01, 10.0)?;
        metres("pairing.max_leg_distance", pr.max_leg_distance, 0.0, 5.0)?;
        unit(
            "pairing.single_leg_min_confidence",
            pr.single_leg_min_confidence,
        )?;
        unit("pairing.single_leg_factor", pr.single_leg_factor)?;
        metres(
            "pairing.merged_pair_min_width",
            pr.merged_pair_min_width,
            0.0,
            5.0,
        )?;
        unit(
            "pairing.merged_pair_min_confidence",
            pr.merged_pair_min_confidence,
        )?;
        unit(
            "lifecycle.min_new_track_confidence",
            lc.min_new_track_confidence,
        )?;
        unit("lifecycle.min_track_confidence", lc.min_track_confidence)?;
        metres(
            "lifecycle.min_new_track_separation",
            lc.min_new_track_separation,
            0.0,
            10.0,
        )?;
        metres("lifecycle.motion_evidence", lc.motion_evidence, 0.0, 100.0)?;
        let tm = self.legs.track_min_confidence;
        if !(0.0..=1.0).contains(&tm) {
            return Err(InputError::bad_field(
                source,
                "legs.track_min_confidence",
                format!("must be in [0, 1], got {tm}"),
            ));
        }
        let l = &self.lifecycle;
        if !(0.0..=1.0).contains(&l.stationary_min_hit_rate) {
            return Err(InputError::bad_field(
                source,
                "lifecycle.stationary_min_hit_rate",
                format!("must be in [0, 1], got {}", l.stationary_min_hit_rate),
            ));
        }
        if l.confirm_hits == 0 || l.confirm_hits > 1000 {
            return Err(InputError::bad_field(
                source,
                "lifecycle.confirm_hits",
                format!("need 1..=1000 detections, got {}", l.confirm_hits),
            ));
        }
        // Durations in seconds: finite, and within what any tracking of people needs. Where 0
        // is allowed it switches the rule off.
        for (name, v, min_zero, max) in [
            (
                "lifecycle.confirm_window_s",
                l.confirm_window_s,
                false,
                60.0,
            ),
            ("lifecycle.max_occluded_s", l.max_occluded_s, false, 600.0),
            (
                "lifecycle.stationary_window_s",
                l.stationary_window_s,
                false,
                600.0,
            ),
            (
                "lifecycle.stationary_max_coast_s",
                l.stationary_max_coast_s,
                true,
                600.0,
            ),
            ("lifecycle.max_weak_s", l.max_weak_s, true, 3600.0),
        ] {
            let low_ok = if min_zero { v >= 0.0 } else { v > 0.0 };
            if !(v.is_finite() && low_ok && v <= max) {
                let low = if min_zero { ">= 0 (0: off)" } else { "> 0" };
                return Err(InputError::bad_field(
                    source,
                    name,
                    format!("seconds: must be finite, {low} and <= {max}, got {v}"),
                ));
            }
        }
        if !(self.depth_max_age.is_finite() && self.depth_max_age >= 0.0) {
            return Err(InputError::bad_field(
                source,
                "depth_max_age",
                format!("must be >= 0, got {}", self.depth_max_age),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Negative, absurd or NaN leg, pairing and lifecycle values are refused by name.
    #[test]
    fn absurd_values_are_refused_by_name() {
        type Edit = fn(&mut TrackerConfig);
        let cases: [(&str, Edit); 5] = [
            ("legs.min_confidence", |c| c.legs.min_confidence = -3.0),
            ("legs.max_range", |c| c.legs.max_range = 1e9),
            ("pairing.max_leg_distance", |c| {
                c.pairing.max_leg_distance = f64::NAN
            }),
            ("pairing.single_leg_factor", |c| {
                c.pairing.single_leg_factor = 2.0
            }),
            ("lifecycle.min_new_track_separation", |c| {
                c.lifecycle.min_new_track_separation = -1.0
            }),
        ];
        assert!(TrackerConfig::new().validate("t").is_ok());
        for (field, set) in cases {
            let mut c = TrackerConfig::new();
            set(&mut c);
            let e = c.validate("t").unwrap_err().to_string();
            assert!(e.contains(&format!("`{field}`")), "{field}: {e}");
        }
    }
}
