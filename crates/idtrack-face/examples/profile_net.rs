//! Per-node time of one network in tract: which ops dominate.
//!
//! `cargo run --release -p idtrack-face --example profile_net -- MODEL N,H,W,C [--iters N] [--top K]`
//! (e.g. `~/.cache/idtrack/models/MobileFaceNet.tflite 1,112,112,3`). The input is a fixed
//! pseudo-random pattern in [-1, 1]; run it under `taskset -c 0` for one-core figures.

use anyhow::{Context, Result};
use idtrack_face::backend::TractNet;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let path: PathBuf = args.next().context("MODEL")?.into();
    let shape: Vec<usize> = args
        .next()
        .context("SHAPE, e.g. 1,112,112,3")?
        .split(',')
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let (mut iters, mut top) = (30usize, 30usize);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--iters" => iters = args.next().context("--iters N")?.parse()?,
            "--top" => top = args.next().context("--top K")?.parse()?,
            _ => anyhow::bail!("unknown argument {a}"),
        }
    }
    let n: usize = shape.iter().product();
    let input: Vec<f32> = (0..n)
        .map(|i| ((i.wrapping_mul(2654435761) % 2001) as f32 / 1000.0) - 1.0)
        .collect();
    let mut net = TractNet::load(&path)?;
    net.profile(&input, &shape, 3)?; // warm-up
    let nodes = net.profile(&input, &shape, iters)?;
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3 / iters as f64;
    let total: f64 = nodes.iter().map(|t| ms(t.time)).sum();
    println!(
        "{}: {} nodes, {total:.2} ms per run (mean of {iters})",
        path.display(),
        nodes.len()
    );
    let mut by_op: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    for t in &nodes {
        let kind = t.op.split_whitespace().next().unwrap_or("").to_string();
        let e = by_op.entry(kind).or_default();
        e.0 += ms(t.time);
        e.1 += 1;
    }
    let mut by_op: Vec<_> = by_op.into_iter().collect();
    by_op.sort_by(|a, b| b.1 .0.total_cmp(&a.1 .0));
    println!("\nby op kind:");
    for (k, (t, c)) in &by_op {
        println!("{t:>8.3} ms {:>5.1} % {c:>4}x {k}", 100.0 * t / total);
    }
    let mut sorted: Vec<_> = nodes.iter().collect();
    sorted.sort_by_key(|t| std::cmp::Reverse(t.time));
    println!("\ntop {top} nodes:");
    for t in sorted.iter().take(top) {
        let op: String = t.op.chars().take(110).collect();
        println!("{:>8.3} ms  {:<40} {op}", ms(t.time), t.name);
    }
    Ok(())
}
