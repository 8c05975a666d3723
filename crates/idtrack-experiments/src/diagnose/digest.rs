//! `idtrack diagnose sim-digest`: one hash per sensor stream of a simulated run (ground-truth
//! controller, seed 1) and optionally a raw dump of every 15th camera frame, to compare two builds
//! of the simulator byte for byte.

use idtrack_core::{DepthData, RunMessage, SensorMessage};
use idtrack_sim::{GroundTruthController, Scenario, Simulator};
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::io::Write;
use std::path::Path;

/// Runs the built-in scenario `name` for `secs` seconds and writes one line: the frame count and
/// the hashes of the scans, colour images, depth images and ground truth. With `dump`, every
/// 15th colour image (raw RGB) and depth image (little-endian u16 millimetres) goes to that file.
pub fn sim_digest(
    name: &str,
    secs: f64,
    dump: Option<&Path>,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let mut sc = Scenario::builtin(name)?;
    sc.duration_s = secs;
    let mut sim = Simulator::new(&sc, 1)?;
    let mut ctrl = GroundTruthController::for_scenario(&sc);
    let (mut hs, mut hr, mut hd, mut hg) = (
        DefaultHasher::new(),
        DefaultHasher::new(),
        DefaultHasher::new(),
        DefaultHasher::new(),
    );
    let mut k = 0;
    let mut f = match dump {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p)
                .map_err(|e| anyhow::anyhow!("creating {}: {e}", p.display()))?,
        )),
        None => None,
    };
    let mut written: std::io::Result<()> = Ok(());
    sim.run_to_end(&mut ctrl, |m| match m {
        RunMessage::Sensor(SensorMessage::Scan(s)) => {
            s.ranges.iter().for_each(|r| r.to_bits().hash(&mut hs))
        }
        RunMessage::Sensor(SensorMessage::Rgb(i)) => {
            i.data.hash(&mut hr);
            if let (Some(f), true, true) = (f.as_mut(), k % 15 == 0, written.is_ok()) {
                written = f.write_all(&i.data);
            }
        }
        RunMessage::Sensor(SensorMessage::Depth(d)) => {
            if let DepthData::U16Mm(v) = &d.data {
                v.hash(&mut hd);
                if let (Some(f), true, true) = (f.as_mut(), k % 15 == 0, written.is_ok()) {
                    written = v.iter().try_for_each(|x| f.write_all(&x.to_le_bytes()));
                }
            }
            k += 1;
        }
        RunMessage::GroundTruth(g) => format!("{:?}", g).hash(&mut hg),
        _ => {}
    });
    written?;
    if let Some(mut f) = f {
        f.flush()?;
    }
    writeln!(
        out,
        "{name} {secs}s frames {k}: scan {:016x} rgb {:016x} depth {:016x} gt {:016x}",
        hs.finish(),
        hr.finish(),
        hd.finish(),
        hg.finish()
    )?;
    Ok(())
}
