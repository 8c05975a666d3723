//! The simulated robot's controller: the latest `/cmd_vel`, as a base driver takes it.

use idtrack_core::{ControlInput, Controller, Twist};

/// A base stops when no command came for this long (simulated seconds), as ROS 2 base drivers'
/// usual `cmd_vel_timeout` does: a controller that died must not leave the robot driving.
pub const CMD_VEL_TIMEOUT_S: f64 = 0.5;

/// Drives the robot with the last `/cmd_vel`, or stops it when that is older than the timeout.
#[derive(Debug, Clone, Default)]
pub struct CmdVelController {
    /// The last command and the simulated time it came at.
    latest: Option<(f64, Twist)>,
    /// What the robot was last told (the simulator keeps it until told otherwise).
    applied: Option<Twist>,
    /// Commands taken, commands refused (a non-finite speed), stops for the timeout.
    pub received: u64,
    pub refused: u64,
    pub timeouts: u64,
}

impl CmdVelController {
    /// A `/cmd_vel` (`linear.x`, `angular.z`) arriving at simulated time `t`; a non-finite one is
    /// refused (counted) and the last good one stays.
    pub fn on_cmd_vel(&mut self, t: f64, linear_x: f64, angular_z: f64) {
        if !(linear_x.is_finite() && angular_z.is_finite()) {
            self.refused += 1;
            return;
        }
        self.received += 1;
        self.latest = Some((
            t,
            Twist {
                linear: linear_x,
                angular: angular_z,
            },
        ));
    }

    /// The command in force at simulated time `t`.
    pub fn command_at(&self, t: f64) -> Twist {
        match self.latest {
            Some((at, tw)) if t - at <= CMD_VEL_TIMEOUT_S => tw,
            _ => Twist::ZERO,
        }
    }
}

impl Controller for CmdVelController {
    /// A new command only when it changes (the simulator holds the last one).
    fn on_message(&mut self, input: &ControlInput<'_>) -> Option<Twist> {
        let want = self.command_at(input.stamp.secs_f64());
        if self.applied == Some(want) {
            return None;
        }
        let was_moving = self.applied.is_some_and(|a| a != Twist::ZERO);
        if want == Twist::ZERO && was_moving && self.latest.is_some_and(|(_, l)| l != Twist::ZERO) {
            self.timeouts += 1;
        }
        self.applied = Some(want);
        Some(want)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_command_holds_until_the_timeout_then_the_robot_stops() {
        let mut c = CmdVelController::default();
        assert_eq!(c.command_at(0.0), Twist::ZERO, "no command: stand still");
        c.on_cmd_vel(1.0, 0.5, -0.25);
        let go = Twist {
            linear: 0.5,
            angular: -0.25,
        };
        assert_eq!(c.command_at(1.2), go);
        assert_eq!(c.command_at(1.0 + CMD_VEL_TIMEOUT_S), go);
        assert_eq!(c.command_at(1.0 + CMD_VEL_TIMEOUT_S + 0.01), Twist::ZERO);
        c.on_cmd_vel(2.0, f64::NAN, 0.0);
        assert_eq!((c.received, c.refused), (1, 1));
        assert_eq!(c.command_at(1.1), go, "the refused one changed nothing");
    }
}
