//! Developer tool without the CLI's dependencies: run a scenario, print speed, write snapshots.
//! `cargo run --release -p idtrack-sim --example quick -- exp2 [seconds] [snapshot_dir] [t1,t2,..]`
use idtrack_core::{RunMessage, SensorMessage};
use idtrack_sim::{GroundTruthController, Scenario, Simulator};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let mut sc = Scenario::load(a.get(1).map(String::as_str).unwrap_or("exp2")).unwrap();
    if let Some(s) = a.get(2) {
        sc.duration_s = s.parse().unwrap();
    }
    let dir = a.get(3).map(std::path::PathBuf::from);
    let times: Vec<f64> = a
        .get(4)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_default();
    let mut sim = Simulator::new(&sc, 1).unwrap();
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    let t = std::time::Instant::now();
    let (mut rgb, mut depth) = (None, None);
    let mut k = 0;
    let mut faces = 0;
    let mut per = vec![(0usize, 0usize, 0usize); sc.people.len()];
    while !sim.is_done() {
        for m in sim.step(&mut ctrl) {
            match m {
                RunMessage::Sensor(SensorMessage::Rgb(i)) => rgb = Some(i),
                RunMessage::Sensor(SensorMessage::Depth(d)) => depth = Some(d),
                RunMessage::GroundTruth(g) => {
                    faces += g.people.iter().filter(|p| p.face_visible).count();
                    if std::env::var("LIST").is_ok() && (g.stamp.secs_f64() * 2.0).fract() < 0.01 {
                        let f: Vec<String> = g
                            .people
                            .iter()
                            .map(|p| {
                                format!(
                                    "{}{}{}",
                                    &p.name[..3],
                                    if p.face_visible { "F" } else { "-" },
                                    if p.visible_to_camera { "C" } else { "-" }
                                )
                            })
                            .collect();
                        println!("{:.1} {}", g.stamp.secs_f64(), f.join(" "));
                    }
                    for (i, p) in g.people.iter().enumerate() {
                        per[i].0 += p.face_visible as usize;
                        per[i].1 += p.visible_to_camera as usize;
                        per[i].2 += p.visible_to_laser as usize;
                    }
                }
                _ => {}
            }
        }
        if let (Some(d), Some(r)) = (&dir, &rgb) {
            if k < times.len()
                && sim.time() >= times[k]
                && (r.stamp.secs_f64() - sim.time()).abs() < 1e-9
            {
                idtrack_sim::snapshot::write_snapshot(d, k, &sim, rgb.as_ref(), depth.as_ref())
                    .unwrap();
                k += 1;
            }
        }
    }
    let w = t.elapsed().as_secs_f64();
    let st = sim.stats();
    let med = |v: &[f32]| {
        let mut v = v.to_vec();
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    println!(
        "{}: {:.1}s sim in {:.2}s = {:.1}x; laser {:.3} ms, camera {:.3} ms, world {:.4} ms; face-visible GT entries {faces}; bumps {}",
        sc.name,
        sc.duration_s,
        w,
        sc.duration_s / w,
        med(&st.laser_ms),
        med(&st.camera_ms),
        med(&st.world_ms),
        st.bumps
    );
    for (p, c) in sc.people.iter().zip(&per) {
        println!(
            "  {}: GT frames with face {}, in camera {}, in laser {}",
            p.name, c.0, c.1, c.2
        );
    }
}
