//! `track-bag --png`: a top-down picture of the tracks over the scans.
use anyhow::{bail, Result};
use idtrack_core::{LaserScan, Track};
use std::path::Path;

/// A top-down picture of one moment, laser frame, forward (x) up and left (y) left: a 1 m grid, all
/// scans faded grey (static structure shows dark), the chosen scan in black, and each track
/// confirmed at that scan as a filled dot (a ring when predicted through an occlusion) with its last
/// `trail` seconds as a line of the same colour (observed parts solid, predicted parts dotted).
pub(super) fn draw_png(
    path: &Path,
    scans: &[(usize, LaserScan)],
    hist: &[(usize, Track)],
    pick: usize,
    trail: f64,
) -> Result<()> {
    let Some((_, now)) = scans.iter().find(|(i, _)| *i == pick) else {
        bail!(
            "--png-scan {pick}: no such scan (the bag has {} usable scans)",
            scans.len()
        );
    };
    let t_now = now.stamp;
    let current: Vec<&Track> = hist
        .iter()
        .filter(|(i, _)| *i == pick)
        .map(|(_, t)| t)
        .collect();
    let ids: std::collections::BTreeSet<u64> = current.iter().map(|t| t.id).collect();
    let trails: Vec<&Track> = hist
        .iter()
        .filter(|(i, t)| *i <= pick && ids.contains(&t.id) && t_now.secs_since(t.stamp) <= trail)
        .map(|(_, t)| t)
        .collect();
    // Fit the view to the chosen scan and the trails (square, 0.5 m margin).
    let pts: Vec<(f64, f64)> = now
        .points()
        .0
        .iter()
        .map(|(_, p)| (p.x, p.y))
        .chain(trails.iter().map(|t| (t.x, t.y)))
        .chain(std::iter::once((0.0, 0.0)))
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let half = ((x1 - x0).max(y1 - y0) / 2.0 + 0.5).clamp(1.0, 30.0);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let size = 900usize;
    let scale = size as f64 / (2.0 * half);
    let mut img = vec![255u8; size * size * 3];
    let to_px = |x: f64, y: f64| -> Option<(usize, usize)> {
        let c = (size as f64 / 2.0 - (y - cy) * scale).round();
        let r = (size as f64 / 2.0 - (x - cx) * scale).round();
        (c >= 0.0 && r >= 0.0 && (c as usize) < size && (r as usize) < size)
            .then_some((c as usize, r as usize))
    };
    let put = |img: &mut Vec<u8>, c: usize, r: usize, col: [u8; 3]| {
        let i = (r * size + c) * 3;
        img[i..i + 3].copy_from_slice(&col);
    };
    let disc = |img: &mut Vec<u8>, px: (usize, usize), rad: f64, col: [u8; 3], ring: bool| {
        let ri = rad.ceil() as i64;
        for dr in -ri..=ri {
            for dc in -ri..=ri {
                let d = ((dr * dr + dc * dc) as f64).sqrt();
                if d > rad || (ring && d < rad - 2.5) {
                    continue;
                }
                let (c, r) = (px.0 as i64 + dc, px.1 as i64 + dr);
                if c >= 0 && r >= 0 && (c as usize) < size && (r as usize) < size {
                    put(img, c as usize, r as usize, col);
                }
            }
        }
    };
    // Grid every metre.
    for k in (x0 - half).floor() as i64..=(x1 + half).ceil() as i64 {
        for t in 0..size {
            let tt = (t as f64 / scale) - half;
            for (x, y) in [(k as f64, cy + tt), (cx + tt, k as f64)] {
                if let Some((c, r)) = to_px(x, y) {
                    put(&mut img, c, r, [228, 228, 228]);
                }
            }
        }
    }
    let step = (scans.len() / 300).max(1);
    for (_, s) in scans.iter().step_by(step) {
        for (_, p) in s.points().0 {
            if let Some((c, r)) = to_px(p.x, p.y) {
                let i = (r * size + c) * 3;
                for v in &mut img[i..i + 3] {
                    *v = v.saturating_sub(12);
                }
            }
        }
    }
    let palette: [[u8; 3]; 8] = [
        [230, 25, 75],
        [60, 180, 75],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 190, 190],
        [240, 50, 230],
        [128, 128, 0],
    ];
    for t in &current {
        let col = palette[(t.id as usize) % palette.len()];
        let mine: Vec<&&Track> = trails.iter().filter(|u| u.id == t.id).collect();
        for w in mine.windows(2) {
            let (a, b) = (w[0], w[1]);
            let steps = ((b.x - a.x).hypot(b.y - a.y) * scale).ceil().max(1.0) as usize;
            for i in 0..=steps {
                if b.is_occluded && i % 6 > 1 {
                    continue;
                }
                let f = i as f64 / steps as f64;
                if let Some(px) = to_px(a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f) {
                    disc(&mut img, px, 1.5, col, false);
                }
            }
        }
    }
    for (_, p) in now.points().0 {
        if let Some(px) = to_px(p.x, p.y) {
            disc(&mut img, px, 1.6, [0, 0, 0], false);
        }
    }
    for t in &current {
        let col = palette[(t.id as usize) % palette.len()];
        if let Some(px) = to_px(t.x, t.y) {
            disc(&mut img, px, 9.0, col, t.is_occluded);
        }
    }
    // The sensor: a red triangle pointing forward (up).
    if let Some((sc, sr)) = to_px(0.0, 0.0) {
        for dr in 0..14i64 {
            for dc in -(dr / 2)..=(dr / 2) {
                let (c, r) = (sc as i64 + dc, sr as i64 - 7 + dr);
                if c >= 0 && r >= 0 && (c as usize) < size && (r as usize) < size {
                    put(&mut img, c as usize, r as usize, [200, 0, 0]);
                }
            }
        }
    }
    idtrack_experiments::charts::write_png(path, size as u32, size as u32, &img)
}
