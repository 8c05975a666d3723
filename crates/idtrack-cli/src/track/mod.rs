//! `idtrack legs train|eval|inspect` (the leg classifier from the leg_tracker bags),
//! `idtrack track-bag` (the anonymous person tracker over a recorded bag, CSV and a top-down PNG)
//! and `idtrack track-sim` (the tracker scored on simulated scenarios), with what they share:
//! the tracker configuration, the leg model and sensor mounts from the command line.
use anyhow::{bail, Context, Result};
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

/// A `TrackerConfig` from JSON, or the runtime's tracker (Hungarian association, the same for
/// every entry point). Fields the file leaves out take the runtime's values.
fn read_config(p: &Option<PathBuf>) -> Result<TrackerConfig> {
    let base = idtrack_pipeline::config::default_tracker();
    let Some(p) = p else { return Ok(base) };
    let s = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
    let user: serde_json::Value =
        serde_json::from_str(&s).with_context(|| format!("{}: not JSON", p.display()))?;
    let mut merged = serde_json::to_value(base)?;
    overlay(&mut merged, user);
    serde_json::from_value::<TrackerConfig>(merged)
        .with_context(|| format!("{}: not a TrackerConfig", p.display()))
}

/// `over`'s fields written into `base`, objects merged field by field.
fn overlay(base: &mut serde_json::Value, over: serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot) => overlay(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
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
