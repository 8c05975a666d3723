//! The tracker's configuration: one nested config per stage, validated as a whole.

use super::{AssociationConfig, KalmanConfig, LifecycleConfig};
use crate::depth::UpperBodyConfig;
use crate::fusion::FusionConfig;
use crate::legs::{LegDetectorConfig, PairingConfig};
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
            depth_max_age: 0.2,
        }
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        self.legs.segment.validate(source)?;
        self.upper_body.validate(source)?;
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
