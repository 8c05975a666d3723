//! Developer tool: per-stream hashes of a run and a raw dump of a few frames, to compare two
//! builds of the simulator byte for byte.
use idtrack_core::{DepthData, RunMessage, SensorMessage};
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::io::Write;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("exp2");
    let secs: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let out = args.get(3).cloned();
    let mut sc = Scenario::builtin(name).unwrap();
    sc.duration_s = secs;
    let mut sim = Simulator::new(&sc, 1).unwrap();
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    let (mut hs, mut hr, mut hd, mut hg) = (
        DefaultHasher::new(),
        DefaultHasher::new(),
        DefaultHasher::new(),
        DefaultHasher::new(),
    );
    let mut k = 0;
    let mut f = out.map(|p| std::fs::File::create(p).unwrap());
    sim.run_to_end(&mut ctrl, |m| match m {
        RunMessage::Sensor(SensorMessage::Scan(s)) => {
            s.ranges.iter().for_each(|r| r.to_bits().hash(&mut hs))
        }
        RunMessage::Sensor(SensorMessage::Rgb(i)) => {
            i.data.hash(&mut hr);
            if let Some(f) = f.as_mut() {
                if k % 15 == 0 {
                    f.write_all(&i.data).unwrap();
                }
            }
        }
        RunMessage::Sensor(SensorMessage::Depth(d)) => {
            if let DepthData::U16Mm(v) = &d.data {
                v.hash(&mut hd);
                if let Some(f) = f.as_mut() {
                    if k % 15 == 0 {
                        for x in v {
                            f.write_all(&x.to_le_bytes()).unwrap();
                        }
                    }
                }
            }
            k += 1;
        }
        RunMessage::GroundTruth(g) => format!("{:?}", g).hash(&mut hg),
        _ => {}
    });
    println!(
        "{name} {secs}s frames {k}: scan {:016x} rgb {:016x} depth {:016x} gt {:016x}",
        hs.finish(),
        hr.finish(),
        hd.finish(),
        hg.finish()
    );
}
