//! `idtrack legs train|eval|inspect` (the leg classifier from the leg_tracker bags),
//! `idtrack track-bag` (the anonymous person tracker over a recorded bag, CSV and a top-down PNG)
//! and `idtrack track-sim` (the tracker scored on simulated scenarios), with what they share:
//! the tracker configuration, the leg model and sensor mounts from the command line.
use anyhow::{bail, Result};
use idtrack_core::SensorMount;
use idtrack_track::{RandomForest, TrackerConfig};
use std::path::PathBuf;
use std::sync::Arc;

mod draw;
mod legs;
mod legs_data;
mod track_bag;
mod track_sim;

pub use legs::{legs, LegsCommand};
pub use track_bag::{track_bag, TrackBagArgs};
pub use track_sim::{track_sim, TrackSimArgs};

/// The `[tracker]` section of a pipeline config file (`--config`, the same file as `identify`'s;
/// see `idtrack config default`), or the runtime's tracker. The whole file is validated: an
/// unknown field or a bad value is an error naming the file and the field.
fn read_config(p: &Option<PathBuf>) -> Result<TrackerConfig> {
    Ok(match p {
        Some(p) => idtrack_pipeline::PipelineConfig::load(p)?.tracker,
        None => idtrack_pipeline::config::default_tracker(),
    })
}

/// A model file (random forest or AdaBoost), or the built-in forest.
fn load_model(p: &Option<PathBuf>) -> Result<Arc<dyn idtrack_track::LegClassifier>> {
    Ok(match p {
        Some(p) => idtrack_track::load_classifier(p)?,
        None => Arc::new(RandomForest::default_model()),
    })
}

pub(crate) fn mount_from(v: &[f64], what: &str) -> Result<SensorMount> {
    if v.len() != 5 || v.iter().any(|x| !x.is_finite()) {
        bail!("{what}: expected 5 finite numbers x,y,z,yaw,pitch, got {v:?}");
    }
    Ok(SensorMount {
        x: v[0],
        y: v[1],
        z: v[2],
        yaw: v[3],
        pitch: v[4],
    })
}

/// An `--association` value.
pub(crate) fn association(m: &str) -> Result<idtrack_track::AssociationMethod> {
    Ok(match m {
        "hungarian" => idtrack_track::AssociationMethod::Hungarian,
        "greedy" => idtrack_track::AssociationMethod::Greedy,
        _ => bail!("--association: expected hungarian or greedy, got {m:?}"),
    })
}
