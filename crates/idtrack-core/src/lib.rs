//! Shared types of idtrack.
//!
//! Every pipeline stage (laser legs, upper bodies, tracker, face recogniser, fusion, following,
//! evaluation) speaks in these types so that stages can be swapped and tested alone. The sensor types
//! mirror the ROS messages robotics engineers already know (`sensor_msgs/LaserScan`, `Image`,
//! `CameraInfo`), and time always travels with the data ([`Stamp`]): no stage reads a clock.

pub mod domain;
pub mod error;
pub mod geometry;
pub mod sensor;
pub mod stream;
pub mod tf;
pub mod time;
pub mod world;

pub use domain::*;
pub use error::InputError;
pub use geometry::*;
pub use sensor::*;
pub use stream::*;
pub use tf::{FrameTransform, TfBuffer, TfError, TfStats};
pub use time::Stamp;
pub use world::*;
