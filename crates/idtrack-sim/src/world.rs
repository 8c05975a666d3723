//! The static world (walls and clutter) and the people; the robot base is in [`crate::robot`].

use crate::geom::{Owner, Part, Prim, Shape};
/// The base moved to its own module; these paths stay valid.
pub use crate::robot::{integrate, Robot};
use crate::scenario::{Facing, PersonConfig, Scenario};
use idtrack_core::{wrap_angle, Pose2D};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Build the walls and clutter of a scenario as primitives.
pub fn static_prims(sc: &Scenario) -> Vec<Prim> {
    let mut out = Vec::new();
    let (hw, hd, h) = (sc.room.width / 2.0, sc.room.depth / 2.0, sc.room.height);
    let corners = [[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]];
    for i in 0..4 {
        out.push(Prim {
            shape: Shape::Segment {
                a: corners[i],
                b: corners[(i + 1) % 4],
            },
            z0: 0.0,
            z1: h,
            // Slightly different shades per wall so corners read in the image.
            colour: shade(sc.room.wall_colour, 1.0 - 0.05 * i as f64),
            owner: Owner::Wall,
        });
    }
    for w in &sc.walls {
        out.push(Prim {
            shape: Shape::Segment { a: w.from, b: w.to },
            z0: 0.0,
            z1: w.height,
            colour: w.colour,
            owner: Owner::Wall,
        });
    }
    let at = |x: f64, y: f64, yaw: f64, lx: f64, ly: f64| {
        let (s, c) = yaw.sin_cos();
        (x + lx * c - ly * s, y + lx * s + ly * c)
    };
    for t in &sc.tables {
        let yaw = t.yaw_deg.to_radians();
        let (ix, iy) = (t.width / 2.0 - 0.06, t.depth / 2.0 - 0.06);
        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let (x, y) = at(t.x, t.y, yaw, sx * ix, sy * iy);
            out.push(clutter(
                Shape::circle(x, y, t.leg_radius),
                0.0,
                t.height - 0.03,
                shade(t.colour, 0.7),
            ));
        }
        out.push(clutter(
            Shape::rect(t.x, t.y, t.width / 2.0, t.depth / 2.0, yaw),
            t.height - 0.03,
            t.height,
            t.colour,
        ));
    }
    for c in &sc.chairs {
        let yaw = c.yaw_deg.to_radians();
        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let (x, y) = at(c.x, c.y, yaw, sx * 0.19, sy * 0.19);
            out.push(clutter(
                Shape::circle(x, y, c.leg_radius),
                0.0,
                0.44,
                shade(c.colour, 0.6),
            ));
        }
        out.push(clutter(
            Shape::rect(c.x, c.y, 0.22, 0.22, yaw),
            0.42,
            0.47,
            c.colour,
        ));
        let (bx, by) = at(c.x, c.y, yaw, -0.2, 0.0);
        out.push(clutter(
            Shape::rect(bx, by, 0.02, 0.22, yaw),
            0.47,
            0.9,
            c.colour,
        ));
    }
    for p in &sc.pillars {
        out.push(clutter(
            Shape::circle(p.x, p.y, p.radius),
            0.0,
            p.height,
            p.colour,
        ));
    }
    for b in &sc.bins {
        out.push(clutter(
            Shape::circle(b.x, b.y, b.radius),
            0.0,
            b.height.min(1.5),
            b.colour,
        ));
    }
    for b in &sc.cabinets {
        out.push(clutter(
            Shape::rect(
                b.x,
                b.y,
                b.width / 2.0,
                b.depth / 2.0,
                b.yaw_deg.to_radians(),
            ),
            0.0,
            b.height,
            b.colour,
        ));
    }
    out
}

fn clutter(shape: Shape, z0: f64, z1: f64, colour: [u8; 3]) -> Prim {
    Prim {
        shape,
        z0,
        z1,
        colour,
        owner: Owner::Clutter,
    }
}

/// Scale a colour's brightness.
pub fn shade(c: [u8; 3], f: f64) -> [u8; 3] {
    [
        (c[0] as f64 * f).clamp(0.0, 255.0) as u8,
        (c[1] as f64 * f).clamp(0.0, 255.0) as u8,
        (c[2] as f64 * f).clamp(0.0, 255.0) as u8,
    ]
}

/// Body dimensions, metres (adult averages; scaled with height where it matters).
pub const LEG_RADIUS: f64 = 0.06;
pub const HEAD_RADIUS: f64 = 0.095;
pub const HEAD_HEIGHT: f64 = 0.235;
/// Lateral offset of each leg from the body centre.
pub const HIP_HALF_WIDTH: f64 = 0.09;
/// Footprint radius used for collision avoidance between people.
pub const BODY_RADIUS: f64 = 0.25;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Plan {
    Delayed { until: f64 },
    Walking,
    Waiting { until: f64 },
    Done,
}

/// A simulated person: state, plan and gait.
#[derive(Debug, Clone)]
pub struct Person {
    pub idx: usize,
    pub cfg: PersonConfig,
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub body_yaw: f64,
    /// Head yaw relative to the body.
    pub head_rel: f64,
    /// Gait phase, radians (legs swing with `sin`).
    pub phase: f64,
    waypoints: Vec<[f64; 2]>,
    wp: usize,
    plan: Plan,
    look_target: f64,
    next_look: f64,
    /// Standing to wait for a robot that fell behind (`PersonConfig::wait_for_robot`).
    waiting_for_robot: bool,
    /// Where the current waypoint was last in sight (`PersonConfig::keep_to_path`).
    in_sight_at: Option<[f64; 2]>,
}

/// Social-force parameters (Helbing & Molnar 1995 style, tuned for a small room).
const TAU: f64 = 0.5;
const A_PEOPLE: f64 = 2.2;
const B_PEOPLE: f64 = 0.3;
const A_WALL: f64 = 4.0;
const B_WALL: f64 = 0.12;
const LAMBDA: f64 = 0.35;
/// One step length, metres; the legs complete half a gait cycle per step.
const STEP_LENGTH: f64 = 0.65;

impl Person {
    pub fn new(
        idx: usize,
        cfg: &PersonConfig,
        jitter: f64,
        robot: Pose2D,
        rng: &mut ChaCha8Rng,
    ) -> Person {
        let waypoints = cfg
            .waypoints
            .iter()
            .map(|w| {
                let r = jitter * rng.gen::<f64>().sqrt();
                let a = rng.gen::<f64>() * 2.0 * PI;
                [w.x + r * a.cos(), w.y + r * a.sin()]
            })
            .collect();
        let body_yaw = if cfg.start_facing_robot {
            (robot.y - cfg.start[1]).atan2(robot.x - cfg.start[0])
        } else {
            cfg.yaw_deg.to_radians()
        };
        Person {
            idx,
            cfg: cfg.clone(),
            x: cfg.start[0],
            y: cfg.start[1],
            vx: 0.0,
            vy: 0.0,
            body_yaw,
            head_rel: 0.0,
            phase: rng.gen::<f64>() * 2.0 * PI,
            waypoints,
            wp: 0,
            plan: if cfg.waypoints.is_empty() {
                Plan::Done
            } else {
                Plan::Delayed {
                    until: cfg.start_delay,
                }
            },
            look_target: 0.0,
            next_look: rng.gen::<f64>() * 2.0,
            waiting_for_robot: false,
            in_sight_at: None,
        }
    }

    pub fn speed(&self) -> f64 {
        (self.vx * self.vx + self.vy * self.vy).sqrt()
    }
    pub fn head_yaw(&self) -> f64 {
        wrap_angle(self.body_yaw + self.head_rel)
    }
    pub fn head_z(&self) -> f64 {
        self.cfg.height - HEAD_HEIGHT / 2.0
    }
    /// Whether no wall or screen stands between this person and the robot.
    fn sees(&self, robot: Pose2D, statics: &[Prim]) -> bool {
        self.sees_point([robot.x, robot.y], statics)
    }
    /// Whether no wall or screen stands between this person and `p`.
    fn sees_point(&self, p: [f64; 2], statics: &[Prim]) -> bool {
        let d = [p[0] - self.x, p[1] - self.y];
        !statics.iter().any(|s| {
            s.owner == Owner::Wall
                && s.shape
                    .intersect([self.x, self.y], d)
                    .is_some_and(|h| h.t_in > 0.0 && h.t_in < 1.0)
        })
    }
    /// Where to walk now: the current waypoint, or with `keep_to_path`, while a wall hides it,
    /// back to where it was last in sight (unless already there).
    fn heading_for(&mut self, statics: &[Prim]) -> [f64; 2] {
        let g = self.waypoints[self.wp];
        if !self.cfg.keep_to_path {
            return g;
        }
        if self.sees_point(g, statics) {
            self.in_sight_at = Some([self.x, self.y]);
            return g;
        }
        match self.in_sight_at {
            Some(p) if (p[0] - self.x).hypot(p[1] - self.y) > 0.15 => p,
            _ => g,
        }
    }
    fn turning_away(&self, t: f64) -> bool {
        self.cfg.turn_away.iter().any(|w| t >= w[0] && t < w[1])
    }

    /// Advance by `dt` seconds at time `t`. `others` are the other people's positions, `statics`
    /// the world's footprints.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        t: f64,
        dt: f64,
        robot: Pose2D,
        robot_radius: f64,
        others: &[(f64, f64)],
        statics: &[Prim],
        rng: &mut ChaCha8Rng,
    ) {
        // Plan: which waypoint, whether to stand.
        let mut facing = Facing::Keep;
        let mut facing_yaw = 0.0;
        loop {
            match self.plan {
                Plan::Delayed { until } if t >= until => self.plan = Plan::Walking,
                Plan::Waiting { until } if t >= until => {
                    self.in_sight_at = None;
                    if self.wp + 1 < self.waypoints.len() {
                        self.wp += 1;
                        self.plan = Plan::Walking;
                    } else if self.cfg.looped {
                        self.wp = 0;
                        self.plan = Plan::Walking;
                    } else {
                        self.plan = Plan::Done;
                    }
                }
                Plan::Walking => {
                    let g = self.waypoints[self.wp];
                    if ((g[0] - self.x).powi(2) + (g[1] - self.y).powi(2)).sqrt() < 0.3 {
                        self.plan = Plan::Waiting {
                            until: t + self.cfg.waypoints[self.wp].wait,
                        };
                    } else {
                        break;
                    }
                }
                _ => break,
            }
        }
        if let Some([beyond, within]) = self.cfg.wait_for_robot {
            let d = (robot.x - self.x).hypot(robot.y - self.y);
            if d < within {
                self.waiting_for_robot = false;
            } else if d > beyond || self.waiting_for_robot {
                // Someone who looks back and cannot see the robot (a wall or screen between
                // them) walks on to where they can, rather than waiting where it cannot find
                // them. Only here can the line of sight change anything, so only here is it cast.
                self.waiting_for_robot = self.sees(robot, statics);
            }
        }
        let mut des = [0.0, 0.0];
        match self.plan {
            Plan::Walking if self.waiting_for_robot => facing = Facing::Robot,
            Plan::Walking => {
                let g = self.heading_for(statics);
                let (dx, dy) = (g[0] - self.x, g[1] - self.y);
                let d = (dx * dx + dy * dy).sqrt().max(1e-6);
                let v = self.cfg.speed * (d / 0.6).min(1.0);
                des = [dx / d * v, dy / d * v];
            }
            Plan::Waiting { .. } | Plan::Done => {
                if let Some(w) = self.cfg.waypoints.get(self.wp) {
                    facing = w.face;
                    facing_yaw = w.yaw_deg.to_radians();
                } else if self.cfg.start_facing_robot {
                    facing = Facing::Robot;
                }
            }
            Plan::Delayed { .. } => {
                if self.cfg.start_facing_robot {
                    facing = Facing::Robot;
                }
            }
        }

        // Social force.
        let mut fx = (des[0] - self.vx) / TAU;
        let mut fy = (des[1] - self.vy) / TAU;
        let spd = self.speed();
        let mut repel = |ox: f64, oy: f64, dist: f64, a: f64, b: f64| {
            let w = if spd > 1e-3 {
                // Anisotropy: what is ahead matters more than what is behind.
                let cos_phi = -(self.vx * ox + self.vy * oy) / spd;
                LAMBDA + (1.0 - LAMBDA) * (1.0 + cos_phi) / 2.0
            } else {
                1.0
            };
            let f = a * (-dist / b).exp() * w;
            fx += f * ox;
            fy += f * oy;
        };
        for &(ox, oy) in others {
            let (dx, dy) = (self.x - ox, self.y - oy);
            let n = (dx * dx + dy * dy).sqrt().max(1e-6);
            repel(dx / n, dy / n, n - 2.0 * BODY_RADIUS, A_PEOPLE, B_PEOPLE);
        }
        {
            let (dx, dy) = (self.x - robot.x, self.y - robot.y);
            let n = (dx * dx + dy * dy).sqrt().max(1e-6);
            repel(
                dx / n,
                dy / n,
                n - BODY_RADIUS - robot_radius,
                A_PEOPLE * 1.5,
                B_PEOPLE,
            );
        }
        for s in statics {
            let (d, n) = s.shape.distance([self.x, self.y]);
            if d < 1.0 {
                repel(n[0], n[1], d - BODY_RADIUS * 0.6, A_WALL, B_WALL);
            }
        }
        self.vx += fx * dt;
        self.vy += fy * dt;
        let vmax = 1.3 * self.cfg.speed;
        let spd = self.speed();
        if spd > vmax {
            self.vx *= vmax / spd;
            self.vy *= vmax / spd;
        }
        if des == [0.0, 0.0] && spd < 0.05 {
            self.vx = 0.0;
            self.vy = 0.0;
        }
        self.x += self.vx * dt;
        self.y += self.vy * dt;
        // Hard constraint: never inside a wall or a piece of furniture.
        for s in statics {
            let (d, n) = s.shape.distance([self.x, self.y]);
            let min = BODY_RADIUS * 0.5;
            if d < min {
                self.x += n[0] * (min - d);
                self.y += n[1] * (min - d);
            }
        }

        // Gait: the phase advances with distance walked.
        let spd = self.speed();
        self.phase = (self.phase + spd * dt / STEP_LENGTH * PI) % (2.0 * PI);

        // Body yaw: along the walking direction, else as the waypoint says.
        let to_robot = (robot.y - self.y).atan2(robot.x - self.x);
        let away = self.turning_away(t);
        let body_target = if spd > 0.2 {
            Some(self.vy.atan2(self.vx))
        } else if away {
            Some(wrap_angle(to_robot + PI))
        } else {
            match facing {
                Facing::Keep => None,
                Facing::Robot => Some(to_robot),
                Facing::Away => Some(wrap_angle(to_robot + PI)),
                Facing::Yaw => Some(facing_yaw),
            }
        };
        if let Some(target) = body_target {
            self.body_yaw = wrap_angle(
                self.body_yaw + rate_limit(wrap_angle(target - self.body_yaw), 3.0 * dt),
            );
        }

        // Head: looks around at random; looks away from the robot in `turn_away` windows; looks at
        // the robot while waiting to face it.
        if t >= self.next_look {
            let amp = self.cfg.look_around_deg.to_radians();
            self.look_target = (rng.gen::<f64>() * 2.0 - 1.0) * amp;
            self.next_look = t + 1.5 + rng.gen::<f64>() * 2.5;
        }
        let head_target = if away {
            wrap_angle(to_robot + PI - self.body_yaw).clamp(-1.4, 1.4)
        } else if matches!(facing, Facing::Robot) && spd < 0.2 {
            wrap_angle(to_robot - self.body_yaw).clamp(-1.2, 1.2) + 0.3 * self.look_target
        } else {
            self.look_target
        };
        self.head_rel =
            (self.head_rel + rate_limit(head_target - self.head_rel, 2.0 * dt)).clamp(-1.5, 1.5);
    }

    /// Leg centres at laser height: hip offset sideways plus the gait's fore-aft swing.
    pub fn legs(&self) -> [[f64; 2]; 2] {
        let (s, c) = self.body_yaw.sin_cos();
        let amp = 0.2 * (self.speed() / 1.0).min(1.2);
        let swing = amp * self.phase.sin();
        let lx = -s * HIP_HALF_WIDTH;
        let ly = c * HIP_HALF_WIDTH;
        [
            [self.x + lx + c * swing, self.y + ly + s * swing],
            [self.x - lx - c * swing, self.y - ly - s * swing],
        ]
    }

    /// The body as primitives (legs, torso, arms, neck, head), appended to `out`.
    pub fn parts(&self, out: &mut Vec<Prim>) {
        let h = self.cfg.height;
        let idx = self.idx as u16;
        let (s, c) = self.body_yaw.sin_cos();
        let mut push = |shape: Shape, z0: f64, z1: f64, colour: [u8; 3], part: Part| {
            out.push(Prim {
                shape,
                z0,
                z1,
                colour,
                owner: Owner::Person { idx, part },
            })
        };
        let legs = self.legs();
        let hip = 0.5 * h;
        push(
            Shape::circle(legs[0][0], legs[0][1], LEG_RADIUS),
            0.0,
            hip,
            self.cfg.trousers,
            Part::LegL,
        );
        push(
            Shape::circle(legs[1][0], legs[1][1], LEG_RADIUS),
            0.0,
            hip,
            self.cfg.trousers,
            Part::LegR,
        );
        let shoulder = 0.82 * h;
        push(
            Shape::ellipse(self.x, self.y, 0.12, 0.2, self.body_yaw),
            hip - 0.02,
            shoulder,
            self.cfg.shirt,
            Part::Torso,
        );
        let arm_swing = -0.35 * 0.2 * (self.speed() / 1.0).min(1.2) * self.phase.sin();
        for (side, part) in [(1.0, Part::ArmL), (-1.0, Part::ArmR)] {
            let ax = self.x - s * 0.245 * side + c * arm_swing * side;
            let ay = self.y + c * 0.245 * side + s * arm_swing * side;
            push(
                Shape::circle(ax, ay, 0.045),
                0.47 * h,
                shoulder - 0.01,
                self.cfg.shirt,
                part,
            );
        }
        push(
            Shape::circle(self.x, self.y, 0.05),
            shoulder,
            h - HEAD_HEIGHT,
            self.cfg.skin,
            Part::Neck,
        );
        push(
            Shape::circle(self.x, self.y, HEAD_RADIUS),
            h - HEAD_HEIGHT,
            h,
            self.cfg.hair,
            Part::Head,
        );
    }
}

fn rate_limit(delta: f64, max: f64) -> f64 {
    delta.clamp(-max, max)
}

/// A standard normal sample (Box-Muller; rand 0.8 has no normal distribution without rand_distr).
pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.gen::<f64>().max(1e-300);
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn walker_reaches_waypoint_and_legs_swing() {
        let mut cfg = PersonConfig {
            name: "a".into(),
            start: [-2.0, 0.0],
            ..Default::default()
        };
        cfg.waypoints.push(crate::scenario::Waypoint {
            x: 2.0,
            y: 0.0,
            wait: 100.0,
            face: Facing::Robot,
            yaw_deg: 0.0,
        });
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let robot = Pose2D::new(0.0, -3.0, 0.0);
        let mut p = Person::new(0, &cfg, 0.0, robot, &mut rng);
        let mut max_sep: f64 = 0.0;
        for k in 0..1000 {
            p.update(k as f64 * 0.01, 0.01, robot, 0.26, &[], &[], &mut rng);
            let l = p.legs();
            max_sep =
                max_sep.max(((l[0][0] - l[1][0]).powi(2) + (l[0][1] - l[1][1]).powi(2)).sqrt());
        }
        assert!(
            (p.x - 2.0).abs() < 0.35 && p.y.abs() < 0.35,
            "{} {}",
            p.x,
            p.y
        );
        assert!(max_sep > 0.35, "legs swing apart while walking: {max_sep}");
        // Standing, facing the robot (below it), legs together.
        let to_robot = (robot.y - p.y).atan2(robot.x - p.x);
        assert!(
            wrap_angle(p.body_yaw - to_robot).abs() < 0.1,
            "{}",
            p.body_yaw
        );
        let l = p.legs();
        let sep = ((l[0][0] - l[1][0]).powi(2) + (l[0][1] - l[1][1]).powi(2)).sqrt();
        assert!((sep - 2.0 * HIP_HALF_WIDTH).abs() < 0.02, "{sep}");
    }

    /// A person at the origin who waits for a robot more than 2.5 m away, on the way to (3.5, 0).
    fn leader_walking_to_x_3_5() -> PersonConfig {
        let mut cfg = PersonConfig {
            name: "a".into(),
            start: [0.0, 0.0],
            yaw_deg: 0.0,
            wait_for_robot: Some([2.5, 1.5]),
            ..Default::default()
        };
        cfg.waypoints.push(crate::scenario::Waypoint {
            x: 3.5,
            y: 0.0,
            wait: 100.0,
            face: Facing::Keep,
            yaw_deg: 0.0,
        });
        cfg
    }

    #[test]
    fn leader_waits_facing_a_robot_that_fell_behind_and_walks_on_when_it_comes() {
        let cfg = leader_walking_to_x_3_5();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut robot = Pose2D::new(-1.0, 0.0, 0.0);
        let mut p = Person::new(0, &cfg, 0.0, robot, &mut rng);
        let mut t = 0.0;
        let mut run = |p: &mut Person, robot: Pose2D, secs: f64, rng: &mut ChaCha8Rng| {
            for _ in 0..(secs / 0.01) as usize {
                p.update(t, 0.01, robot, 0.26, &[], &[], rng);
                t += 0.01;
            }
        };
        // The robot stands at x = -1: the person walks off, stops once 2.5 m from it (slowing down
        // takes a few tenths of a metre)...
        run(&mut p, robot, 10.0, &mut rng);
        let d = (p.x - robot.x).hypot(p.y - robot.y);
        assert!((2.5..3.1).contains(&d), "stopped {d:.2} m from the robot");
        assert!(p.speed() < 0.05, "standing: {}", p.speed());
        // ... turned round to face it, head included.
        let to_robot = (robot.y - p.y).atan2(robot.x - p.x);
        assert!(
            wrap_angle(p.head_yaw() - to_robot).abs() < 0.35,
            "{}",
            p.head_yaw()
        );
        // Still waiting while the robot is 2 m away (between the two distances).
        robot = Pose2D::new(p.x - 2.0, 0.0, 0.0);
        run(&mut p, robot, 3.0, &mut rng);
        assert!(p.speed() < 0.05);
        // Within 1.5 m: walks on to the waypoint.
        robot = Pose2D::new(p.x - 1.2, 0.0, 0.0);
        run(&mut p, robot, 8.0, &mut rng);
        assert!((p.x - 3.5).abs() < 0.35, "reached the waypoint: {:.2}", p.x);
    }

    #[test]
    fn leader_who_cannot_see_the_robot_walks_on_instead_of_waiting() {
        let cfg = leader_walking_to_x_3_5();
        let robot = Pose2D::new(-1.0, 0.0, 0.0);
        // A screen across the line of sight, between the robot and the person's whole walk.
        let screen = |owner| Prim {
            shape: Shape::Segment {
                a: [-0.5, -1.0],
                b: [-0.5, 1.0],
            },
            z0: 0.0,
            z1: 2.0,
            colour: [0, 0, 0],
            owner,
        };
        let walk = |statics: &[Prim]| {
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut p = Person::new(0, &cfg, 0.0, robot, &mut rng);
            for k in 0..1000 {
                p.update(k as f64 * 0.01, 0.01, robot, 0.26, &[], statics, &mut rng);
            }
            p.x
        };
        // Behind the screen it walks on to the waypoint, 4.5 m from the robot...
        let x = walk(&[screen(Owner::Wall)]);
        assert!((x - 3.5).abs() < 0.35, "walked on to {x:.2}");
        // ... where furniture (seen over) does not hide the robot: it waits at about 2.5 m.
        let x = walk(&[screen(Owner::Clutter)]);
        assert!(x < 2.2, "waited at {x:.2}");
    }
}
