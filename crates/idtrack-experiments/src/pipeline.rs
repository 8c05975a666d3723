//! The runtime pipeline of one method on the simulator's robot.
//!
//! The experiments build every method from the runtime's [`PipelineConfig`] with the defaults
//! (so what they measure is what `idtrack identify` and a robot run); only the fusion, the
//! robot's mounts and, in closed loop, the follow mode differ.

use crate::Method;
use idtrack_core::SensorMount;
use idtrack_fusion::{FollowMode, ImprovedConfig};
use idtrack_pipeline::{FollowSettings, Mounts, Pipeline, PipelineConfig};
use idtrack_sim::Simulator;

/// The config of `method` on a robot with these mounts, following in `follow` when given.
pub fn config(
    method: Method,
    laser: SensorMount,
    camera: SensorMount,
    follow: Option<&FollowMode>,
) -> PipelineConfig {
    let mut c = PipelineConfig::with_fusion(method.fusion());
    c.mounts = Mounts {
        laser_from_tf: false,
        laser,
        camera,
    };
    if let Some(m) = follow {
        c.follow = FollowSettings::with_mode(m);
    }
    c
}

/// The pipeline of `method` on the simulator's robot.
pub fn pipeline(
    method: Method,
    sim: &Simulator,
    follow: Option<&FollowMode>,
) -> anyhow::Result<Pipeline> {
    let c = config(method, sim.laser_mount(), sim.camera_mount(), follow);
    Ok(Pipeline::new(&c)?)
}

/// The improved fusion with `cfg` on the simulator's robot (ablations).
pub fn improved_pipeline(
    cfg: ImprovedConfig,
    sim: &Simulator,
    follow: Option<&FollowMode>,
) -> anyhow::Result<Pipeline> {
    let mut c = config(
        Method::Improved,
        sim.laser_mount(),
        sim.camera_mount(),
        follow,
    );
    c.fusion.improved = cfg;
    Ok(Pipeline::new(&c)?)
}

#[cfg(test)]
mod tests {
    use crate::runner::operator_labels;
    use idtrack_core::{GroundTruthFrame, GroundTruthPerson, Pose2D, Stamp};

    #[test]
    fn the_operator_labels_people_where_the_robot_sees_them() {
        let person = |id, name: &str, x, y| GroundTruthPerson {
            id,
            name: name.into(),
            x,
            y,
            z: 1.6,
            body_yaw: 0.0,
            head_yaw: 0.0,
            visible_to_laser: true,
            visible_to_camera: true,
            face_visible: true,
        };
        // The robot at (1, 2) facing +y: base (bx, by) is world (1 - by, 2 + bx).
        let gt = GroundTruthFrame {
            stamp: Stamp::ZERO,
            robot: Pose2D::new(1.0, 2.0, std::f64::consts::FRAC_PI_2),
            people: vec![person(0, "alice", 0.1, 4.1), person(1, "bob", 2.1, 3.9)],
        };
        let l = operator_labels(&gt);
        assert_eq!(l.len(), 2);
        for ((n, x, y), (name, bx, by)) in l.iter().zip([("alice", 2.1, 0.9), ("bob", 1.9, -1.1)]) {
            assert_eq!(n, name);
            assert!(
                (x - bx).abs() < 1e-9 && (y - by).abs() < 1e-9,
                "{n}: {x} {y}"
            );
        }
    }
}
