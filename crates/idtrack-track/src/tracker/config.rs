//! The tracker's configuration: one nested config per stage, validated as a whole.

use super::{AssociationConfig, KalmanConfig, LifecycleConfig};
use crate::depth::UpperBodyConfig;
use crate::fusion::FusionConfig;
use crate::legs::{LegDetectorConfig, PairingConfig};
use crate::static_map::StaticMapConfig;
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
            depth_max_age: 0.2,
        }
    }
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        self.legs.segment.validate(source)?;
        self.upper_body.validate(source)?;
        self.static_map.validate(source)?;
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
        if l.stationary_window == 0 || l.stationary_window > 32 {
            return Err(InputError::bad_field(
                source,
                "lifecycle.stationary_window",
                format!("need 1..=32 frames, got {}", l.stationary_window),
            ));
        }
        if l.confirm_hits == 0 || l.confirm_window < l.confirm_hits || l.confirm_window > 32 {
            return Err(InputError::bad_field(
                source,
                "lifecycle.confirm_hits/confirm_window",
                format!(
                    "need 1 <= confirm_hits <= confirm_window <= 32, got {} of {}",
                    l.confirm_hits, l.confirm_window
                ),
            ));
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
