//! Write and read throughput of a recorded run: one simulated second with scans at 12 Hz (1600 beams),
//! 640x480 RGB and 16UC1 depth at 30 Hz, robot state and ground truth at every camera frame.
//!
//! `cargo bench -p idtrack-io --bench run_io` prints, per compression setting, the file size per
//! simulated second, and criterion reports the time to write / read that second (throughput in raw
//! message bytes). It also prints the CPU time (all threads) per simulated second, which is what a
//! recording takes from a simulation whatever else the machine runs: the recorder keeps up with a
//! simulation running at up to `1 / CPU` times real time. Results: `docs/recording.md`.
//!
//! The images are synthetic but shaped like the simulator's: flat walls and floor with shading, a few
//! people as coloured blocks, per-pixel noise of a few levels, and depth from the same planes with
//! noise growing with distance and holes at edges. Pure noise would not compress and flat colour would
//! compress far too well; this sits in between, as rendered scenes do.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use idtrack_core::{
    CameraInfo, DepthData, DepthImage, Frame, GroundTruthFrame, GroundTruthPerson, LaserScan,
    Odometry, Pose2D, RgbImage, RunMessage, SensorMessage, Stamp, Twist,
};
use idtrack_io::{ChunkCompression, RunReader, RunWriter, RunWriterOptions};
use std::time::Duration;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    /// Roughly normal, mean 0, sd 1 (sum of uniforms).
    fn gauss(&mut self) -> f64 {
        (0..4)
            .map(|_| (self.next() >> 11) as f64 / (1u64 << 53) as f64)
            .sum::<f64>()
            * 1.732
            - 3.464
    }
}

const W: u32 = 640;
const H: u32 = 480;

fn frame(k: u32, rng: &mut Rng) -> (RgbImage, DepthImage) {
    let stamp = Stamp::from_secs_f64(k as f64 / 30.0);
    let mut rgb = RgbImage::new(stamp, W, H);
    let mut depth = vec![0u16; (W * H) as usize];
    let horizon = 200;
    for v in 0..H {
        for u in 0..W {
            // Wall above the horizon at 5 m, floor below getting closer towards the bottom.
            let (mut c, mut z) = if v < horizon {
                ([180.0, 175.0, 160.0], 5.0)
            } else {
                let z = 1.2 * 525.0 / (v - horizon + 1) as f64;
                ([120.0, 100.0, 80.0], z.min(8.0))
            };
            // Three people moving sideways: a torso block and a head.
            for p in 0..3u32 {
                let cx = ((k * 4 + p * 200) % W) as i32;
                let du = u as i32 - cx;
                if du.abs() < 40 && (150..430).contains(&v) {
                    c = [
                        [200.0, 40.0, 40.0],
                        [40.0, 160.0, 60.0],
                        [50.0, 60.0, 190.0],
                    ][p as usize];
                    z = 2.0 + p as f64;
                }
                if du.abs() < 18 && (100..150).contains(&v) {
                    c = [220.0, 180.0, 150.0];
                    z = 2.0 + p as f64;
                }
            }
            let shade = 1.0 - 0.3 * (u as f64 / W as f64);
            let n = rng.gauss() * 2.0;
            rgb.put(u, v, c.map(|x| (x * shade + n).clamp(0.0, 255.0) as u8));
            let hole = (rng.next() % 100) < 3;
            let zn = z + rng.gauss() * 0.002 * z * z;
            depth[(v * W + u) as usize] = if hole { 0 } else { (zn * 1000.0) as u16 };
        }
    }
    (
        rgb,
        DepthImage {
            stamp,
            width: W,
            height: H,
            data: DepthData::U16Mm(depth),
        },
    )
}

fn scan(k: u32, rng: &mut Rng) -> LaserScan {
    LaserScan {
        stamp: Stamp::from_secs_f64(k as f64 / 12.0),
        frame: Frame::Laser,
        frame_id: String::new(),
        angle_min: -std::f32::consts::PI,
        angle_increment: 0.225f32.to_radians(),
        time_increment: 0.0,
        scan_time: 1.0 / 12.0,
        range_min: 0.2,
        range_max: 25.0,
        ranges: (0..1600)
            .map(|i| {
                if rng.next().is_multiple_of(50) {
                    f32::INFINITY
                } else {
                    (4.0 + (i as f64 * 0.01).sin() + rng.gauss() * 0.01) as f32
                }
            })
            .collect(),
        intensities: vec![],
    }
}

/// One simulated second of messages, in stamp order, and its raw payload size in bytes.
fn one_second() -> (Vec<RunMessage>, u64) {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut msgs: Vec<RunMessage> = vec![SensorMessage::CameraInfo {
        stamp: Stamp::ZERO,
        info: CameraInfo::d435_640x480(),
    }
    .into()];
    for k in 0..12 {
        msgs.push(SensorMessage::Scan(scan(k, &mut rng)).into());
    }
    for k in 0..30 {
        let (rgb, depth) = frame(k, &mut rng);
        let stamp = rgb.stamp;
        msgs.push(SensorMessage::Rgb(rgb).into());
        msgs.push(SensorMessage::Depth(depth).into());
        msgs.push(
            SensorMessage::Odometry(Odometry {
                stamp,
                odom: Pose2D::new(k as f64 * 0.0101, 0.0, 0.1),
                twist: Twist::new(0.3, 0.0),
            })
            .into(),
        );
        msgs.push(RunMessage::GroundTruth(GroundTruthFrame {
            stamp,
            robot: Pose2D::new(k as f64 * 0.01, 0.0, 0.1),
            people: (0..3)
                .map(|i| GroundTruthPerson {
                    id: i,
                    name: format!("person_{i}"),
                    x: 2.0 + i as f64,
                    y: 0.1 * k as f64,
                    z: 1.65,
                    body_yaw: 0.0,
                    head_yaw: 0.0,
                    visible_to_laser: true,
                    visible_to_camera: true,
                    face_visible: i == 0,
                })
                .collect(),
        }));
    }
    msgs.sort_by_key(|m| m.stamp());
    let raw = msgs
        .iter()
        .map(|m| match m.sensor() {
            Some(SensorMessage::Rgb(i)) => i.data.len() as u64,
            Some(SensorMessage::Depth(d)) => d.width as u64 * d.height as u64 * 2,
            Some(SensorMessage::Scan(s)) => s.ranges.len() as u64 * 4,
            _ => 100,
        })
        .sum();
    (msgs, raw)
}

/// User + system CPU time of this process (all threads), from `/proc/self/stat` (Linux; clock
/// ticks of 1/100 s). NaN elsewhere.
fn process_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which is in parentheses): utime and stime are the 12th and
    // 13th of them.
    let rest = &stat[stat.rfind(')').map(|i| i + 2).unwrap_or(0)..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn settings() -> Vec<(&'static str, RunWriterOptions)> {
    let base = RunWriterOptions::default();
    let zstd = |level| RunWriterOptions {
        compression: ChunkCompression::Zstd { level },
        ..base.clone()
    };
    vec![
        ("zstd1(default)", base.clone()),
        (
            "zstd1+2workers",
            RunWriterOptions {
                compression_threads: 2,
                ..base.clone()
            },
        ),
        ("zstd-fast3", zstd(-3)),
        ("zstd3", zstd(3)),
        (
            "lz4",
            RunWriterOptions {
                compression: ChunkCompression::Lz4,
                ..base.clone()
            },
        ),
        (
            "none",
            RunWriterOptions {
                compression: ChunkCompression::None,
                ..base
            },
        ),
    ]
}

fn bench(c: &mut Criterion) {
    let (msgs, raw) = one_second();
    let dir = tempfile::tempdir().unwrap();
    println!(
        "\nraw payload per simulated second: {:.1} MB",
        raw as f64 / 1e6
    );
    println!(
        "{:<18} {:>13} {:>6} {:>18} {:>14}",
        "setting", "MB/sim-second", "ratio", "CPU s/sim-second", "max x realtime"
    );
    for (name, opts) in settings() {
        let p = dir.path().join(format!("{name}.mcap"));
        // CPU time of all threads (caller + writer + zstd workers) is what the recording takes
        // from a simulation, whatever else the machine is doing; wall time is what criterion shows.
        let reps = 3;
        let cpu0 = process_cpu_seconds();
        let mut w = RunWriter::create_with(&p, opts.clone()).unwrap();
        for _ in 0..reps {
            for m in &msgs {
                w.write(m).unwrap();
            }
        }
        w.finish().unwrap();
        let cpu = (process_cpu_seconds() - cpu0) / reps as f64;
        let mut w = RunWriter::create_with(&p, opts).unwrap();
        for m in &msgs {
            w.write(m).unwrap();
        }
        let s = w.finish().unwrap();
        println!(
            "{name:<18} {:>13.2} {:>6.2} {:>18.3} {:>14.1}",
            s.bytes as f64 / 1e6,
            raw as f64 / s.bytes as f64,
            cpu,
            1.0 / cpu
        );
    }

    let mut g = c.benchmark_group("write_1s");
    g.throughput(Throughput::Bytes(raw));
    g.sample_size(10)
        .measurement_time(Duration::from_secs(6))
        .warm_up_time(Duration::from_secs(1));
    for (name, opts) in settings() {
        let p = dir.path().join("w.mcap");
        g.bench_with_input(BenchmarkId::from_parameter(name), &opts, |b, opts| {
            b.iter(|| {
                let mut w = RunWriter::create_with(&p, opts.clone()).unwrap();
                for m in &msgs {
                    w.write(m).unwrap();
                }
                w.finish().unwrap()
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("read_1s");
    g.throughput(Throughput::Bytes(raw));
    g.sample_size(10)
        .measurement_time(Duration::from_secs(6))
        .warm_up_time(Duration::from_secs(1));
    for (name, _) in settings() {
        let p = dir.path().join(format!("{name}.mcap"));
        g.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                let mut n = 0;
                for m in RunReader::open(&p).unwrap() {
                    std::hint::black_box(m.unwrap());
                    n += 1;
                }
                assert_eq!(n, msgs.len());
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
