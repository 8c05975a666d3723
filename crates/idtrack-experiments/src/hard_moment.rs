//! The README's "hard moment": one frame of a follow run where the paper's SNNTS and our improved
//! fusion disagree about the target, drawn top-down (`idtrack experiments hard-moment`).
//!
//! The improved fusion drives the robot (as in the final system) and SNNTS runs beside it on the
//! very same messages and faces, so both panels show the same instant of the same world. The frame
//! is picked automatically: SNNTS has put the target's name on the wrong person, the improved
//! fusion has it right, another person is near the target's line of sight, and the target's face is
//! not visible, as many of these as one frame has (the earliest of the best).

use crate::face_model::FaceModelParams;
use crate::pipeline::pipeline;
use crate::runner::{follow_mode, gallery_names, scenario, Rig, RunSettings};
use crate::Method;
use idtrack_core::{FaceObservation, GroundTruthFrame, IdentifiedPerson, Pose2D, SensorMessage};
use idtrack_sim::{FaceSet, Simulator};
use nalgebra::Point2;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Arc;

/// An estimate within this distance of the person whose name it carries is correct (the
/// scoring gate).
const CORRECT_M: f64 = 0.75;

/// One scan's state, world frame.
#[derive(Debug, Clone)]
pub struct Moment {
    pub t: f64,
    pub gt: GroundTruthFrame,
    /// (name, x, y) of each method's named estimates, world frame.
    pub snnts: Vec<(String, f64, f64)>,
    pub improved: Vec<(String, f64, f64)>,
    /// Names of the faces recognised in the last image.
    pub faces: Vec<String>,
    pub score: u32,
    pub why: Vec<&'static str>,
}

/// Estimates in the world frame; an unnamed track has the name "?".
fn to_world(robot: &Pose2D, people: &[IdentifiedPerson]) -> Vec<(String, f64, f64)> {
    people
        .iter()
        .map(|p| {
            let q = robot.transform_point(Point2::new(p.x, p.y));
            (p.name.clone().unwrap_or_else(|| "?".into()), q.x, q.y)
        })
        .collect()
}

/// Where `name`'s estimates are relative to the truth: Some(true) when every one is on the right
/// person, Some(false) when any is on someone else / nobody, None when there is none.
fn named_right(est: &[(String, f64, f64)], gt: &GroundTruthFrame, name: &str) -> Option<bool> {
    let p = gt.people.iter().find(|p| p.name == name)?;
    let mut named = est.iter().filter(|e| e.0 == name).peekable();
    named.peek()?;
    Some(named.all(|e| (e.1 - p.x).hypot(e.2 - p.y) < CORRECT_M))
}

fn judge(m: &mut Moment, target: &str) {
    let mut why = Vec::new();
    let mut score = 0;
    if named_right(&m.snnts, &m.gt, target) == Some(false) {
        score += 4;
        why.push("SNNTS puts the target's name on the wrong person");
    }
    if named_right(&m.improved, &m.gt, target) == Some(true) {
        score += 2;
        why.push("improved has the target right");
    }
    let people = m.gt.people_in_base();
    if let Some(t) = people.iter().find(|p| p.1 == target) {
        let (tb, td) = (t.3.atan2(t.2), t.2.hypot(t.3));
        let crossing = people.iter().any(|p| {
            p.1 != target
                && ((p.3.atan2(p.2) - tb).abs() < 20f64.to_radians() && p.2.hypot(p.3) < td
                    || (p.2 - t.2).hypot(p.3 - t.3) < 1.0)
        });
        if crossing {
            score += 2;
            why.push("another person is crossing near the target");
        }
    }
    if m.gt
        .people
        .iter()
        .any(|p| p.name == target && !p.face_visible)
    {
        score += 1;
        why.push("the target's face is not visible");
    }
    m.score = score;
    m.why = why;
}

/// Run `exp` (a follow experiment) with the improved fusion driving and SNNTS beside it, and
/// return the hardest frame and the trails of everyone (world frame, last `trail_s` seconds).
pub fn find(
    exp: &str,
    seed: u64,
    settings: &RunSettings,
    params: FaceModelParams,
    trail_s: f64,
) -> anyhow::Result<(Moment, Vec<GroundTruthFrame>)> {
    let sc = scenario(exp, settings)?;
    let mode = follow_mode(&sc)?
        .ok_or_else(|| anyhow::anyhow!("{exp}: the robot stands still; pick exp3, exp4 or exp5"))?;
    let target = sc
        .target
        .clone()
        .ok_or_else(|| anyhow::anyhow!("scenario {exp}: field `target` is needed"))?;
    let face_set = Arc::new(FaceSet::embedded()?);
    let mut sim = Simulator::with_faces(&sc, seed, face_set)?;
    let mut faces = crate::runner::ModelFaces::new(params, gallery_names(), seed);
    // SNNTS sees each message first, then the improved fusion, which drives.
    let snnts = pipeline(Method::Snnts, &sim, None)?;
    let driver = pipeline(Method::Improved, &sim, Some(&mode))?;
    let mut rig = Rig::new(&mut faces, vec![snnts, driver], sim.camera_mount());
    let mut best: Option<(Moment, usize)> = None;
    let mut history: Vec<GroundTruthFrame> = Vec::new();
    while !sim.is_done() {
        let msgs = sim.step(&mut rig);
        let Some(stamp) = msgs.iter().find_map(|m| match m {
            SensorMessage::Scan(s) => Some(s.stamp),
            _ => None,
        }) else {
            continue;
        };
        let Some(gt) = msgs.iter().find_map(|m| match m {
            SensorMessage::GroundTruth(g) => Some(g.clone()),
            _ => None,
        }) else {
            continue;
        };
        history.push(gt.clone());
        let mut m = Moment {
            t: stamp.secs_f64(),
            snnts: to_world(&gt.robot, &rig.pipelines[0].people(stamp)),
            improved: to_world(&gt.robot, &rig.pipelines[1].people(stamp)),
            faces: rig
                .last_faces
                .iter()
                .filter(|f: &&FaceObservation| f.is_known())
                .map(|f| f.name.clone())
                .collect(),
            gt,
            score: 0,
            why: vec![],
        };
        judge(&mut m, &target);
        if best.as_ref().is_none_or(|b| m.score > b.0.score) {
            best = Some((m, history.len() - 1));
        }
    }
    let (m, at) = best.ok_or_else(|| anyhow::anyhow!("{exp}: no scans were simulated"))?;
    let from = m.t - trail_s;
    let trail = history[..=at]
        .iter()
        .filter(|g| g.stamp.secs_f64() >= from)
        .cloned()
        .collect();
    Ok((m, trail))
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(30, 136, 229),
    RGBColor(142, 36, 170),
    RGBColor(251, 140, 0),
    RGBColor(0, 137, 123),
    RGBColor(109, 76, 65),
];
const WRONG: RGBColor = RGBColor(229, 57, 53);
const RIGHT: RGBColor = RGBColor(67, 160, 71);

/// Draw the moment: two panels (SNNTS, improved), the same ground truth in both.
pub fn draw(
    m: &Moment,
    trail: &[GroundTruthFrame],
    exp: &str,
    target: &str,
    path: &Path,
) -> anyhow::Result<()> {
    crate::charts::save_drawing(path, (1500, 820), |root| {
        let (title, rest) = root.split_vertically(60);
        let (body, _legend) = rest.split_vertically(700);
        title.draw(&Text::new(
            format!("{exp}, t = {:.1} s, the robot follows '{target}'", m.t),
            (20, 8),
            ("sans-serif", 22),
        ))?;
        let why = if m.why.is_empty() {
            "no disagreement found".to_string()
        } else {
            m.why.join("; ")
        };
        title.draw(&Text::new(why, (20, 36), ("sans-serif", 16)))?;
        // A square window around the robot and the people.
        let xs: Vec<f64> =
            m.gt.people
                .iter()
                .map(|p| p.x)
                .chain([m.gt.robot.x])
                .chain(trail.iter().map(|g| g.robot.x))
                .collect();
        let ys: Vec<f64> =
            m.gt.people
                .iter()
                .map(|p| p.y)
                .chain([m.gt.robot.y])
                .chain(trail.iter().map(|g| g.robot.y))
                .collect();
        let (x0, x1) = (
            xs.iter().copied().fold(f64::INFINITY, f64::min),
            xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let (y0, y1) = (
            ys.iter().copied().fold(f64::INFINITY, f64::min),
            ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let half = ((x1 - x0).max(y1 - y0) / 2.0 + 1.2).max(2.5);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let colour = |name: &str| {
            let k = m.gt.people.iter().position(|p| p.name == name).unwrap_or(0);
            PALETTE[k % PALETTE.len()]
        };
        let panels = body.split_evenly((1, 2));
        for (area, (label, est)) in panels.iter().zip([
            ("SNNTS (the paper's method)", &m.snnts),
            ("improved fusion (ours)", &m.improved),
        ]) {
            let mut chart = ChartBuilder::on(area)
                .caption(label, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(30)
                .y_label_area_size(40)
                // Room on the right for the labels, which are written to the right of each disc.
                .build_cartesian_2d((cx - half)..(cx + half + 1.2), (cy - half)..(cy + half))?;
            chart
                .configure_mesh()
                .x_desc("x (m, world)")
                .y_desc("y (m)")
                .light_line_style(WHITE.mix(0.0))
                .draw()?;
            // Trails of the last seconds.
            for (k, p) in m.gt.people.iter().enumerate() {
                let pts: Vec<(f64, f64)> = trail
                    .iter()
                    .filter_map(|g| g.people.get(k).map(|q| (q.x, q.y)))
                    .collect();
                chart.draw_series(LineSeries::new(
                    pts,
                    colour(&p.name).mix(0.35).stroke_width(2),
                ))?;
            }
            let robot_trail: Vec<(f64, f64)> =
                trail.iter().map(|g| (g.robot.x, g.robot.y)).collect();
            chart.draw_series(LineSeries::new(robot_trail, BLACK.mix(0.3).stroke_width(2)))?;
            // The robot and its camera's field of view.
            let r = &m.gt.robot;
            let at =
                |d: f64, a: f64| (r.x + d * (r.theta + a).cos(), r.y + d * (r.theta + a).sin());
            chart.draw_series(std::iter::once(Polygon::new(
                vec![at(0.3, 0.0), at(0.2, 2.4), at(0.2, -2.4)],
                BLACK.filled(),
            )))?;
            let fov = 34.7f64.to_radians();
            for a in [fov, -fov] {
                chart.draw_series(LineSeries::new(
                    vec![(r.x, r.y), at(4.0, a)],
                    BLACK.mix(0.25),
                ))?;
            }
            // Ground truth: a disc per person, the head's direction, whether the face is visible.
            for p in &m.gt.people {
                let c = colour(&p.name);
                chart.draw_series(std::iter::once(Circle::new((p.x, p.y), 14, c.filled())))?;
                let (hx, hy) = (p.x + 0.45 * p.head_yaw.cos(), p.y + 0.45 * p.head_yaw.sin());
                chart.draw_series(LineSeries::new(
                    vec![(p.x, p.y), (hx, hy)],
                    c.stroke_width(3),
                ))?;
                let tag = format!(
                    "{}{} ({})",
                    p.name,
                    if p.name == target { " [target]" } else { "" },
                    if p.face_visible {
                        "face visible"
                    } else {
                        "face hidden"
                    }
                );
                chart.draw_series(std::iter::once(Text::new(
                    tag,
                    (p.x + 0.2, p.y - 0.25),
                    ("sans-serif", 13).into_font().color(&c),
                )))?;
            }
            // The method's estimates: a cross with its name, a line to the person of that name.
            for (name, x, y) in est.iter() {
                let owner = m.gt.people.iter().find(|p| &p.name == name);
                let ok = owner.is_some_and(|p| (p.x - x).hypot(p.y - y) < CORRECT_M);
                let c = match (name.as_str(), ok) {
                    ("?", _) => RGBColor(120, 120, 120),
                    (_, true) => RIGHT,
                    _ => WRONG,
                };
                if let Some(p) = owner {
                    chart.draw_series(LineSeries::new(
                        vec![(*x, *y), (p.x, p.y)],
                        c.mix(0.7).stroke_width(2),
                    ))?;
                }
                chart.draw_series(std::iter::once(Cross::new((*x, *y), 9, c.stroke_width(3))))?;
                chart.draw_series(std::iter::once(Text::new(
                    format!("\"{name}\""),
                    (*x + 0.15, *y + 0.3),
                    ("sans-serif", 17).into_font().color(&c),
                )))?;
            }
        }
        let legend = [
            format!(
                "Discs: true positions (line: where the head looks), faded: last {:.0} s; black triangle: robot, grey lines: camera field of view.",
                trail.last().zip(trail.first()).map_or(0.0, |(a, b)| a.stamp.secs_f64() - b.stamp.secs_f64()),
            ),
            format!(
                "Crosses: the method's tracks with the name it gives them; green = on the person of that name, red = on someone else (line to the true owner), grey = unnamed. Faces recognised in the last image: {}.",
                if m.faces.is_empty() { "none".to_string() } else { m.faces.join(", ") }
            ),
        ];
        for (k, line) in legend.iter().enumerate() {
            root.draw(&Text::new(
                line.as_str(),
                (20, 772 + 20 * k as i32),
                ("sans-serif", 14),
            ))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::{GroundTruthPerson, Stamp};

    fn person(id: u32, name: &str, x: f64, y: f64, face: bool) -> GroundTruthPerson {
        GroundTruthPerson {
            id,
            name: name.into(),
            x,
            y,
            z: 1.7,
            body_yaw: 0.0,
            head_yaw: 0.0,
            visible_to_laser: true,
            visible_to_camera: true,
            face_visible: face,
        }
    }

    /// A person crossing between the robot and the target, SNNTS's target name on the crosser.
    #[test]
    fn a_crossing_with_a_wrong_target_name_is_the_hardest_moment() {
        let gt = GroundTruthFrame {
            stamp: Stamp::ZERO,
            robot: Pose2D::default(),
            people: vec![
                person(0, "obama", 3.0, 0.0, false),
                person(1, "biden", 1.5, 0.2, true),
            ],
        };
        let mut m = Moment {
            t: 0.0,
            gt: gt.clone(),
            snnts: vec![("obama".into(), 1.5, 0.2), ("obama".into(), 3.0, 0.1)],
            improved: vec![("obama".into(), 3.1, 0.0), ("?".into(), 1.5, 0.2)],
            faces: vec![],
            score: 0,
            why: vec![],
        };
        judge(&mut m, "obama");
        assert_eq!(m.score, 4 + 2 + 2 + 1, "{:?}", m.why);
        // Both right and nobody near: nothing hard about it.
        let mut calm = m.clone();
        calm.gt.people[1].x = -2.0;
        calm.gt.people[0].face_visible = true;
        calm.snnts = vec![("obama".into(), 3.0, 0.0)];
        judge(&mut calm, "obama");
        assert_eq!(calm.score, 2, "{:?}", calm.why);
    }
}
