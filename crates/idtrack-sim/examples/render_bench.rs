//! Developer tool: minimum wall time of one camera frame and one scan on exp2's first state
//! (the minimum filters out other processes on a shared machine).
use idtrack_sim::{camera::CameraRenderer, faces::FaceSet, laser::LaserSim, world, Scenario};
use rand::SeedableRng;

fn main() {
    let sc = Scenario::builtin("exp2").unwrap();
    let faces = FaceSet::embedded().expect("built-in photos");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let robot = idtrack_core::Pose2D::new(sc.robot.x, sc.robot.y, 0.0);
    let people: Vec<_> = sc
        .people
        .iter()
        .enumerate()
        .map(|(i, p)| world::Person::new(i, p, 0.0, robot, &mut rng))
        .collect();
    let mut prims = world::static_prims(&sc);
    for p in &people {
        p.parts(&mut prims);
    }
    let mut cam = CameraRenderer::new(&sc.camera, &mut rng);
    let mut eps = vec![Default::default(); people.len()];
    let mut best = f64::MAX;
    let mut phases = [f32::MAX; 5];
    for _ in 0..100 {
        let t = std::time::Instant::now();
        let f = cam.render(
            idtrack_core::Stamp::ZERO,
            robot,
            1.2,
            2.7,
            [120, 100, 90],
            [220; 3],
            &prims,
            &people,
            &sc.lighting,
            &faces,
            &mut eps,
            &mut rng,
        );
        std::hint::black_box(f);
        best = best.min(t.elapsed().as_secs_f64());
        for (p, q) in phases.iter_mut().zip(cam.phase_ms) {
            *p = p.min(q);
        }
    }
    println!("phase minima (columns, rasterise, faces, rgb noise, depth) ms: {phases:?}");
    let mut laser = LaserSim::new(&sc.laser);
    let mut lbest = f64::MAX;
    for _ in 0..100 {
        let t = std::time::Instant::now();
        std::hint::black_box(laser.render(
            idtrack_core::Stamp::ZERO,
            robot,
            0.25,
            &prims,
            people.len(),
            &mut rng,
        ));
        lbest = lbest.min(t.elapsed().as_secs_f64());
    }
    println!(
        "camera frame min {:.3} ms, scan min {:.3} ms",
        best * 1e3,
        lbest * 1e3
    );
}
