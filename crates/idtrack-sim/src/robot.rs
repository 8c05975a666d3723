//! The robot base: a differential drive that integrates commanded twists under its limits, and
//! the odometry it reports.

use crate::scenario::{OdomConfig, RobotConfig};
use crate::world::gauss;
use idtrack_core::{wrap_angle, Pose2D, Twist};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Wheel slip and the per-run yaw scale error of odometry (see [`OdomConfig`]). It draws from its
/// own random stream, so switching it on leaves every other stream of a run as it was, and off
/// it multiplies the odometric twist by exactly 1.
#[derive(Debug, Clone)]
pub struct Slip {
    rate_hz: f64,
    duration_s: f64,
    linear_std: f64,
    angular_std: f64,
    /// Per-run scale error of odometric yaw rate, fraction.
    pub yaw_scale: f64,
    /// Seconds left of the current slip event, and its linear and yaw-rate scale errors.
    left_s: f64,
    linear: f64,
    angular: f64,
    /// Slip events so far.
    pub events: u64,
    rng: ChaCha8Rng,
}

impl Slip {
    /// No slip and no yaw scale error.
    pub fn off() -> Slip {
        Slip::new(&OdomConfig::default(), 0)
    }

    /// The slip of `cfg`, its per-run yaw scale error drawn from `seed`.
    pub fn new(cfg: &OdomConfig, seed: u64) -> Slip {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let yaw_scale = if cfg.yaw_scale_std > 0.0 {
            cfg.yaw_scale_std * gauss(&mut rng)
        } else {
            0.0
        };
        Slip {
            rate_hz: cfg.slip_rate_hz,
            duration_s: cfg.slip_duration_s,
            linear_std: cfg.slip_linear_std,
            angular_std: cfg.slip_angular_std,
            yaw_scale,
            left_s: 0.0,
            linear: 0.0,
            angular: 0.0,
            events: 0,
            rng,
        }
    }

    /// Whether a slip event is under way.
    pub fn slipping(&self) -> bool {
        self.left_s > 0.0
    }

    /// Advance by `dt` and give the factors of odometric speed and yaw rate for this step.
    fn step(&mut self, dt: f64) -> (f64, f64) {
        if self.left_s <= 0.0 && self.rate_hz > 0.0 && self.rng.gen::<f64>() < self.rate_hz * dt {
            self.left_s = self.duration_s;
            self.linear = self.linear_std * gauss(&mut self.rng);
            self.angular = self.angular_std * gauss(&mut self.rng);
            self.events += 1;
        }
        let (lin, ang) = if self.left_s > 0.0 {
            self.left_s -= dt;
            (1.0 + self.linear, 1.0 + self.angular)
        } else {
            (1.0, 1.0)
        };
        (lin, (1.0 + self.yaw_scale) * ang)
    }
}

/// A differential-drive base that integrates a commanded twist under speed and acceleration limits.
#[derive(Debug, Clone)]
pub struct Robot {
    pub pose: Pose2D,
    pub odom: Pose2D,
    pub twist: Twist,
    pub cmd: Twist,
    pub cfg: RobotConfig,
    /// Per-run odometric scale error (fraction) and current yaw-rate bias (rad/s).
    pub odom_scale: f64,
    pub yaw_bias: f64,
    /// Wheel slip and yaw scale error of the odometry ([`Slip::off`] unless the simulator sets it).
    pub slip: Slip,
    /// Times the base refused to move because it would have hit something.
    pub bumps: u64,
}

impl Robot {
    pub fn new(cfg: &RobotConfig, odom_scale: f64) -> Robot {
        let pose = Pose2D::new(cfg.x, cfg.y, cfg.yaw_deg.to_radians());
        Robot {
            pose,
            odom: pose,
            twist: Twist::ZERO,
            cmd: Twist::ZERO,
            cfg: cfg.clone(),
            odom_scale,
            yaw_bias: 0.0,
            slip: Slip::off(),
            bumps: 0,
        }
    }

    /// Advance by `dt`. `blocked(x, y)` says whether the footprint at a position collides.
    pub fn update(
        &mut self,
        dt: f64,
        angular_noise: f64,
        rng: &mut ChaCha8Rng,
        blocked: impl Fn(f64, f64) -> bool,
    ) {
        let vmax = self.cfg.max_linear;
        let wmax = self.cfg.max_angular_deg.to_radians();
        let v_cmd = if self.cmd.linear.is_finite() {
            self.cmd.linear.clamp(-vmax, vmax)
        } else {
            0.0
        };
        let w_cmd = if self.cmd.angular.is_finite() {
            self.cmd.angular.clamp(-wmax, wmax)
        } else {
            0.0
        };
        let dv = self.cfg.max_linear_acc * dt;
        let dw = self.cfg.max_angular_acc_deg.to_radians() * dt;
        let v = self.twist.linear + (v_cmd - self.twist.linear).clamp(-dv, dv);
        let w = self.twist.angular + (w_cmd - self.twist.angular).clamp(-dw, dw);
        let next = integrate(self.pose, v, w, dt);
        if v != 0.0 && blocked(next.x, next.y) {
            // Bumper: refuse the translation, keep turning.
            self.bumps += 1;
            self.twist = Twist::new(0.0, w);
            self.pose = integrate(self.pose, 0.0, w, dt);
        } else {
            self.twist = Twist::new(v, w);
            self.pose = next;
        }
        if angular_noise > 0.0 {
            self.yaw_bias += angular_noise * dt.sqrt() * gauss(rng);
        }
        let (slip_v, slip_w) = self.slip.step(dt);
        let vo = self.twist.linear * (1.0 + self.odom_scale) * slip_v;
        let wo = self.twist.angular * slip_w
            + if self.twist.linear != 0.0 || self.twist.angular != 0.0 {
                self.yaw_bias
            } else {
                0.0
            };
        self.odom = integrate(self.odom, vo, wo, dt);
    }
}

/// Exact unicycle integration over `dt`.
pub fn integrate(p: Pose2D, v: f64, w: f64, dt: f64) -> Pose2D {
    if w.abs() < 1e-9 {
        Pose2D::new(
            p.x + v * dt * p.theta.cos(),
            p.y + v * dt * p.theta.sin(),
            p.theta,
        )
    } else {
        let th = p.theta + w * dt;
        Pose2D::new(
            p.x + v / w * (th.sin() - p.theta.sin()),
            p.y - v / w * (th.cos() - p.theta.cos()),
            wrap_angle(th),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use std::f64::consts::PI;

    #[test]
    fn unicycle_circle() {
        // A quarter circle of radius 1.
        let p = integrate(Pose2D::new(0.0, 0.0, 0.0), 1.0, 1.0, PI / 2.0);
        assert!(
            (p.x - 1.0).abs() < 1e-9
                && (p.y - 1.0).abs() < 1e-9
                && (p.theta - PI / 2.0).abs() < 1e-9
        );
    }

    #[test]
    fn robot_respects_limits() {
        let cfg = RobotConfig::default();
        let mut r = Robot::new(&cfg, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        r.cmd = Twist::new(5.0, 50.0);
        r.update(0.1, 0.0, &mut rng, |_, _| false);
        assert!(
            (r.twist.linear - 0.1).abs() < 1e-9,
            "acceleration limited: {:?}",
            r.twist
        );
        for _ in 0..100 {
            r.update(0.1, 0.0, &mut rng, |_, _| false);
        }
        assert!((r.twist.linear - 1.2).abs() < 1e-9);
        assert!((r.twist.angular - 300f64.to_radians()).abs() < 1e-9);
        let before = r.pose;
        r.update(0.1, 0.0, &mut rng, |_, _| true);
        assert_eq!(r.twist.linear, 0.0);
        assert!(((r.pose.x - before.x).powi(2) + (r.pose.y - before.y).powi(2)).sqrt() < 1e-12);
        assert_eq!(r.bumps, 1);
    }
}
