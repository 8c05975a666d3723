//! `idtrack bench node`: the live node's latency over loopback DDS at a robot's sensor load,
//! from a Cyclone DDS peer (scripts/ros2_camera_peer.py): a laser at 12 Hz and a 640 x 480
//! camera at 30 Hz (colour, aligned depth, camera info), from a short simulated Exp 5
//! recording with faces. The node is this binary's `idtrack node`, in its own process, as on
//! a robot; it prints its own latencies, counts and CPU, the peer the scan-to-`/people` round
//! trip it saw.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::process::{Command, Stdio};

#[derive(Args)]
pub struct NodeBenchArgs {
    /// Seconds of sensor load.
    #[arg(long, default_value_t = 30.0, value_parser = crate::args::positive)]
    pub seconds: f64,
    /// The Python with `cyclonedds` (scripts/cyclonedds_venv.sh makes one); default
    /// `$IDTRACK_CYCLONEDDS_PYTHON`.
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// The peer script (default: scripts/ros2_camera_peer.py under the current folder).
    #[arg(long, default_value = "scripts/ros2_camera_peer.py")]
    pub peer: PathBuf,
    /// Run the face networks (default); `--faces false`: laser and depth only.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub faces: bool,
    /// The DDS domain (default 77, away from a robot's 0).
    #[arg(long, default_value_t = 77)]
    pub domain: u16,
}

pub fn run(a: NodeBenchArgs) -> Result<()> {
    let python = match a.python.clone().or_else(|| std::env::var_os("IDTRACK_CYCLONEDDS_PYTHON").map(Into::into)) {
        Some(p) => p,
        None => bail!("--python: no Python with cyclonedds given (nor IDTRACK_CYCLONEDDS_PYTHON); scripts/cyclonedds_venv.sh makes one"),
    };
    if !a.peer.is_file() {
        bail!(
            "--peer: {}: no such file (run from the repository's root, or give its path)",
            a.peer.display()
        );
    }
    let exe = std::env::current_exe().context("this program's path")?;
    let dir = tempfile::tempdir().context("a temporary folder")?;
    let run = dir.path().join("exp5.mcap");
    eprintln!("bench node: recording 3 s of Exp 5 with a 30 Hz camera ...");
    let st = Command::new(&exe)
        .args([
            "sim",
            "--scenario",
            "exp5",
            "--seed",
            "1",
            "--duration",
            "3",
            "--camera-rate",
            "30",
            "--quiet",
            "--out",
        ])
        .arg(&run)
        .status()
        .context("idtrack sim")?;
    if !st.success() {
        bail!("idtrack sim failed");
    }
    let stream = dir.path().join("stream.bin");
    idtrack_io::peer_stream::write(&run, &stream)?;
    let params = dir.path().join("params.yaml");
    std::fs::write(
        &params,
        format!(
            "idtrack:\n  ros__parameters:\n    faces:\n      enabled: {}\n",
            a.faces
        ),
    )?;
    let node = Command::new(&exe)
        .args(["node", "--params"])
        .arg(&params)
        .args(["--timeout-s", &format!("{}", a.seconds + 15.0)])
        .env("ROS_DOMAIN_ID", a.domain.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .context("idtrack node")?;
    let out = dir.path().join("peer.jsonl");
    eprintln!(
        "bench node: {} s of laser 12 Hz + camera 30 Hz 640 x 480 over loopback DDS ...",
        a.seconds
    );
    let peer = Command::new(&python)
        .arg(&a.peer)
        .args(["--domain", &a.domain.to_string(), "--stream"])
        .arg(&stream)
        .args([
            "--bench-s",
            &a.seconds.to_string(),
            "--settle-s",
            "1",
            "--out",
        ])
        .arg(&out)
        .output()
        .context("the Cyclone DDS peer")?;
    // The node stops on SIGINT with its summary.
    let pid = node.id().to_string();
    let _ = Command::new("kill").args(["-INT", &pid]).status();
    let node_out = node.wait_with_output()?;
    if !peer.status.success() {
        bail!("the peer failed: {}", String::from_utf8_lossy(&peer.stderr));
    }
    let text = std::fs::read_to_string(&out)?;
    let summary: serde_json::Value = serde_json::from_str(text.lines().last().unwrap_or("{}"))?;
    let s = &summary["summary"];
    println!("| | |\n|---|---|");
    for (k, label) in [
        ("scans_sent", "scans sent"),
        ("scans_answered", "scans answered"),
        ("scans_unanswered", "scans dropped (unanswered)"),
        ("images_sent", "colour images sent"),
        (
            "scan_to_people_p50_ms",
            "scan to /people p50, ms (peer round trip)",
        ),
        (
            "scan_to_people_p99_ms",
            "scan to /people p99, ms (peer round trip)",
        ),
        (
            "scan_to_people_max_ms",
            "scan to /people max, ms (peer round trip)",
        ),
        (
            "max_scan_interval_ms",
            "longest time between two scans sent, ms",
        ),
    ] {
        println!("| {label} | {} |", s[k]);
    }
    for l in String::from_utf8_lossy(&node_out.stderr).lines() {
        if l.starts_with("idtrack node: camera:")
            || l.starts_with("idtrack node: latency:")
            || l.starts_with("idtrack node: CPU:")
            || l.starts_with("idtrack node: stopped")
        {
            println!("{l}");
        }
    }
    Ok(())
}
