//! idtrack-sim: a deterministic simulator of a mobile robot with a 2D LiDAR and an RGB-D camera in
//! a room with walking people, our stand-in for the paper's Vicon room.
//!
//! ```no_run
//! use idtrack_sim::{GroundTruthController, Scenario, Simulator};
//! let sc = Scenario::builtin("exp2").unwrap();
//! let mut sim = Simulator::new(&sc, 1).unwrap();
//! let mut ctrl = GroundTruthController::for_scenario(&sc);
//! sim.run_to_end(&mut ctrl, |msg| { let _ = msg.stamp(); });
//! ```
//!
//! * All geometry is vertical extrusions; one 2D ray caster ([`geom`]) serves the laser and the
//!   camera's column renderer ([`camera`]), which is what makes it fast.
//! * Every stream has its own clock; a ground-truth frame is emitted at every stamp.
//! * Scenarios are TOML ([`Scenario`]); `exp1`..`exp5` are built in.

pub mod camera;
pub mod controller;
pub mod faces;
pub mod geom;
pub mod laser;
pub mod robot;
pub mod scenario;
pub mod sim;
pub mod snapshot;
pub mod statics;
pub mod world;

pub use controller::{GroundTruthController, GtControllerConfig};
pub use faces::FaceSet;
pub use scenario::{ControllerKind, Scenario, ScenarioError};
pub use sim::{SimError, SimStats, Simulator};
pub use statics::StaticStructure;
