//! What the appearance cue costs per colour + depth image pair: `extract` on frames the simulator
//! renders (640x480, Exp 1 with its three people and Exp 5 at 30 s), tracks at the true positions.
//! `cargo bench -p idtrack-fusion --bench appearance`.
use criterion::{criterion_group, criterion_main, Criterion};
use idtrack_core::{
    ControlInput, Controller, DepthImage, GroundTruthFrame, RgbImage, RunMessage, SensorMessage,
    Twist,
};
use idtrack_fusion::appearance::extract;
use idtrack_fusion::history::track;
use idtrack_fusion::{AppearanceConfig, CameraGeometry};
use idtrack_sim::{Scenario, Simulator};

struct Still;
impl Controller for Still {
    fn on_message(&mut self, _: &ControlInput<'_>) -> Option<Twist> {
        None
    }
}

/// The first colour, depth and ground-truth frame at or after `at` seconds (seed 1).
fn frame(exp: &str, at: f64) -> (RgbImage, DepthImage, GroundTruthFrame, CameraGeometry) {
    let sc = Scenario::builtin(exp).expect("builtin scenario");
    let mut sim = Simulator::new(&sc, 1).expect("scenario");
    let cam = CameraGeometry::new(sim.camera_info(), sim.camera_mount());
    while !sim.is_done() {
        let msgs = sim.step(&mut Still);
        let (mut rgb, mut depth, mut gt) = (None, None, None);
        for m in msgs {
            match m {
                RunMessage::Sensor(SensorMessage::Rgb(i)) => rgb = Some(i),
                RunMessage::Sensor(SensorMessage::Depth(d)) => depth = Some(d),
                RunMessage::GroundTruth(g) => gt = Some(g),
                _ => {}
            }
        }
        if let (Some(rgb), Some(depth), Some(gt)) = (rgb, depth, gt) {
            if rgb.stamp.secs_f64() >= at {
                return (rgb, depth, gt, cam);
            }
        }
    }
    panic!("{exp}: no frame at {at} s");
}

fn bench(c: &mut Criterion) {
    let cfg = AppearanceConfig::default();
    for (exp, at) in [("exp1", 1.0), ("exp5", 30.0)] {
        let (rgb, depth, gt, cam) = frame(exp, at);
        let tracks: Vec<_> = gt
            .people_in_base()
            .iter()
            .map(|p| track(p.0 as u64, rgb.stamp, p.2, p.3, 0.0, 0.0))
            .collect();
        let described = extract(&rgb, &depth, &cam, &tracks, &cfg)
            .expect("one frame")
            .iter()
            .filter(|(_, d)| d.is_ok())
            .count();
        let name = format!(
            "appearance extract {exp} at {at} s ({described} of {} tracks described)",
            tracks.len()
        );
        c.bench_function(&name, |b| {
            b.iter(|| extract(&rgb, &depth, &cam, &tracks, &cfg).expect("one frame"))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
