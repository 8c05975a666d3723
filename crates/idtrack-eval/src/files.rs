//! Offline scoring of files: the MOTChallenge text format and a positions CSV.
//!
//! * MOTChallenge: `frame,id,bb_left,bb_top,bb_width,bb_height[,conf[,...]]`, separated by commas
//!   or whitespace, no header. Read as py-motmetrics' `io.loadtxt(fmt='mot15-2D')` reads it: the
//!   corner is shifted by (-1, -1) (MATLAB's 1-based pixels), rows with `conf < min_confidence`
//!   (default -1) are dropped and counted. Unlike py-motmetrics, a row without a `conf` column is
//!   kept (pandas would read NaN and drop it silently).
//! * Positions: CSV with a header naming at least `frame,id,x,y` (any order), optionally `z` and
//!   `name`; other columns are ignored. Metres, ground plane (`z` is read but not used for
//!   distances). A row with a frame and nothing else (`12,,,`) declares a frame with no objects.
//!
//! Frames are scored in increasing frame order over the union of the frames of both files
//! (py-motmetrics' `compare_to_groundtruth`); within a frame, rows keep their file order.
//! Blank lines and lines starting with `#` are skipped. Any malformed row is an error naming the
//! file and line.

use crate::error::EvalError;
use crate::identity::{IdentityConfig, IdentityMetrics, IdentityScorer};
use crate::mot::{MotAccumulator, MotConfig, MotMetrics};
use idtrack_core::BoundingBox;
use nalgebra::Point2;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Input file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    MotChallenge,
    Positions,
}

/// One object in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub id: u64,
    pub geometry: Geometry,
    pub name: Option<String>,
    /// 1-based line in the file.
    pub line: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry {
    Point(Point2<f64>),
    Box(BoundingBox),
}

/// A parsed file: entries grouped by frame.
#[derive(Debug, Clone, Default)]
pub struct Sequence {
    pub path: PathBuf,
    pub frames: BTreeMap<i64, Vec<Entry>>,
    pub rows: usize,
    /// Rows dropped because their confidence is below `min_confidence` (MOTChallenge).
    pub skipped_low_confidence: usize,
    /// Whether the file has a `name` column (positions).
    pub has_names: bool,
}

fn perr(path: &Path, line: usize, message: impl Into<String>) -> EvalError {
    EvalError::Parse {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

/// The file's text, without the UTF-8 byte-order mark some editors write first (it would hide
/// the header and make a positions file look like MOTChallenge).
fn read_text(path: &Path) -> Result<String, EvalError> {
    let text = std::fs::read_to_string(path).map_err(|e| EvalError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    })
}

fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// Guess the format from the first content line: a header (starts with a letter) means positions.
/// `None` for a file with no content (an empty file says nothing about its format).
pub fn detect_format(path: &Path) -> Result<Option<Format>, EvalError> {
    let text = read_text(path)?;
    let first = content_lines(&text).next().map(|(_, l)| l.to_string());
    Ok(first.map(|l| {
        if l.starts_with(|c: char| c.is_ascii_alphabetic()) {
            Format::Positions
        } else {
            Format::MotChallenge
        }
    }))
}

fn parse_f64(path: &Path, line: usize, field: &str, s: &str) -> Result<f64, EvalError> {
    let v: f64 = s.parse().map_err(|_| {
        perr(
            path,
            line,
            format!("field `{field}`: `{s}` is not a number"),
        )
    })?;
    if !v.is_finite() {
        return Err(perr(
            path,
            line,
            format!("field `{field}`: `{s}` is not finite"),
        ));
    }
    Ok(v)
}

/// Integers, also written as integral floats (`3.000`), as many trackers write them.
fn parse_int(path: &Path, line: usize, field: &str, s: &str) -> Result<i64, EvalError> {
    if let Ok(v) = s.parse::<i64>() {
        return Ok(v);
    }
    let v = parse_f64(path, line, field, s)?;
    if v.fract() != 0.0 || v.abs() > 9.0e15 {
        return Err(perr(
            path,
            line,
            format!("field `{field}`: `{s}` is not an integer"),
        ));
    }
    Ok(v as i64)
}

fn parse_id(path: &Path, line: usize, s: &str) -> Result<u64, EvalError> {
    let v = parse_int(path, line, "id", s)?;
    u64::try_from(v).map_err(|_| perr(path, line, format!("field `id`: `{s}` is negative")))
}

fn push_entry(seq: &mut Sequence, frame: i64, e: Entry) {
    seq.frames.entry(frame).or_default().push(e);
}

/// The same id twice in one frame is an error on the later line (checked per frame after
/// reading: frames are small, and a file-wide map of (frame, id) would dominate the run time).
fn check_duplicates(seq: &Sequence) -> Result<(), EvalError> {
    let mut first: Option<(usize, usize, u64, i64)> = None; // (line, first line, id, frame)
    for (&frame, entries) in &seq.frames {
        let mut idx: Vec<usize> = (0..entries.len()).collect();
        idx.sort_by_key(|&i| (entries[i].id, entries[i].line));
        for w in idx.windows(2) {
            let (a, b) = (&entries[w[0]], &entries[w[1]]);
            if a.id == b.id && !matches!(first, Some(f) if f.0 <= b.line) {
                first = Some((b.line, a.line, a.id, frame));
            }
        }
    }
    match first {
        Some((line, first_line, id, frame)) => Err(perr(
            &seq.path,
            line,
            format!("id {id} appears twice in frame {frame} (first on line {first_line})"),
        )),
        None => Ok(()),
    }
}

/// Read a MOTChallenge file (see the module docs).
pub fn read_motchallenge(path: &Path, min_confidence: f64) -> Result<Sequence, EvalError> {
    let text = read_text(path)?;
    let mut seq = Sequence {
        path: path.to_path_buf(),
        ..Default::default()
    };
    for (ln, l) in content_lines(&text) {
        let fields: Vec<&str> = if l.contains(',') {
            l.split(',').map(str::trim).collect()
        } else {
            l.split_whitespace().collect()
        };
        if fields.len() < 6 {
            return Err(perr(
                path,
                ln,
                format!(
                    "expected at least 6 fields (frame,id,bb_left,bb_top,bb_width,bb_height), found {}",
                    fields.len()
                ),
            ));
        }
        let frame = parse_int(path, ln, "frame", fields[0])?;
        let id = parse_id(path, ln, fields[1])?;
        let x = parse_f64(path, ln, "bb_left", fields[2])?;
        let y = parse_f64(path, ln, "bb_top", fields[3])?;
        let w = parse_f64(path, ln, "bb_width", fields[4])?;
        let h = parse_f64(path, ln, "bb_height", fields[5])?;
        seq.rows += 1;
        if let Some(c) = fields.get(6).filter(|c| !c.is_empty()) {
            let conf = parse_f64(path, ln, "conf", c)?;
            if conf < min_confidence {
                seq.skipped_low_confidence += 1;
                continue;
            }
        }
        let b = BoundingBox {
            x: x - 1.0,
            y: y - 1.0,
            w,
            h,
        };
        push_entry(
            &mut seq,
            frame,
            Entry {
                id,
                geometry: Geometry::Box(b),
                name: None,
                line: ln,
            },
        );
    }
    check_duplicates(&seq)?;
    Ok(seq)
}

fn unquote(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('"')
        .and_then(|t| t.strip_suffix('"'))
        .unwrap_or(s)
}

/// Read a positions CSV (see the module docs).
pub fn read_positions(path: &Path) -> Result<Sequence, EvalError> {
    let text = read_text(path)?;
    let mut seq = Sequence {
        path: path.to_path_buf(),
        ..Default::default()
    };
    let mut lines = content_lines(&text);
    let Some((hl, header)) = lines.next() else {
        return Ok(seq); // empty file: no frames
    };
    let cols: Vec<String> = header
        .split(',')
        .map(|c| unquote(c).to_ascii_lowercase())
        .collect();
    for (i, c) in cols.iter().enumerate() {
        if cols[..i].contains(c) {
            return Err(perr(path, hl, format!("header names column `{c}` twice")));
        }
    }
    let col = |n: &str| cols.iter().position(|c| c == n);
    let need = |n: &str| {
        col(n).ok_or_else(|| {
            perr(
                path,
                hl,
                format!("header `{header}` has no `{n}` column (need frame,id,x,y[,z][,name])"),
            )
        })
    };
    let (cf, ci, cx, cy) = (need("frame")?, need("id")?, need("x")?, need("y")?);
    let cn = col("name");
    seq.has_names = cn.is_some();
    for (ln, l) in lines {
        let fields: Vec<&str> = l.split(',').map(unquote).collect();
        let get = |c: usize| fields.get(c).copied().unwrap_or("");
        let frame_s = get(cf);
        if frame_s.is_empty() {
            return Err(perr(path, ln, "field `frame` is empty"));
        }
        let frame = parse_int(path, ln, "frame", frame_s)?;
        seq.rows += 1;
        let (id_s, x_s, y_s) = (get(ci), get(cx), get(cy));
        if id_s.is_empty() && x_s.is_empty() && y_s.is_empty() {
            seq.frames.entry(frame).or_default(); // a frame with no objects
            continue;
        }
        for (n, s) in [("id", id_s), ("x", x_s), ("y", y_s)] {
            if s.is_empty() {
                return Err(perr(path, ln, format!("field `{n}` is empty")));
            }
        }
        if fields.len() > cols.len() {
            return Err(perr(
                path,
                ln,
                format!("{} fields but the header has {}", fields.len(), cols.len()),
            ));
        }
        let id = parse_id(path, ln, id_s)?;
        let p = Point2::new(
            parse_f64(path, ln, "x", x_s)?,
            parse_f64(path, ln, "y", y_s)?,
        );
        if let Some(cz) = col("z") {
            let z = get(cz);
            if !z.is_empty() {
                parse_f64(path, ln, "z", z)?;
            }
        }
        let name = cn.map(get).filter(|n| !n.is_empty()).map(str::to_string);
        push_entry(
            &mut seq,
            frame,
            Entry {
                id,
                geometry: Geometry::Point(p),
                name,
                line: ln,
            },
        );
    }
    check_duplicates(&seq)?;
    Ok(seq)
}

/// Options of [`evaluate_files`] (the `idtrack eval` flags).
#[derive(Debug, Clone, PartialEq)]
pub struct EvalOptions {
    /// `None`: detect from the files.
    pub format: Option<Format>,
    /// Largest `1 - IoU` for boxes (MOTChallenge), default 0.5.
    pub iou: Option<f64>,
    /// Largest distance in metres for positions, default 0.75.
    pub max_dist: Option<f64>,
    /// MOTChallenge rows with a lower confidence are dropped (py-motmetrics default: -1).
    pub min_confidence: f64,
    /// Target person for the identity metrics (needs `name` columns).
    pub target: Option<String>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            format: None,
            iou: None,
            max_dist: None,
            min_confidence: -1.0,
            target: None,
        }
    }
}

/// Result of scoring two files.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    pub format: Format,
    /// The gate: `1 - IoU` for boxes, metres for positions.
    pub threshold: f64,
    pub gt_rows: usize,
    pub hyp_rows: usize,
    pub skipped_low_confidence: usize,
    pub mot: MotMetrics,
    /// When both files name people.
    pub identity: Option<IdentityMetrics>,
}

/// Score the hypothesis file against the ground-truth file.
pub fn evaluate_files(gt: &Path, hyp: &Path, opts: &EvalOptions) -> Result<EvalReport, EvalError> {
    let format = match opts.format {
        Some(f) => f,
        None => match (detect_format(gt)?, detect_format(hyp)?) {
            (Some(a), Some(b)) if a != b => {
                return Err(EvalError::Io {
                    path: hyp.to_path_buf(),
                    message: format!(
                        "looks like {b:?} but the ground truth looks like {a:?}; pass --format"
                    ),
                })
            }
            (Some(a), _) | (None, Some(a)) => a,
            (None, None) => Format::MotChallenge,
        },
    };
    let mut cfg = MotConfig::default();
    // Each format has one gate; the other flag is a mistake worth reporting.
    let (gate, slot, wrong, field, hint) = match format {
        Format::MotChallenge => (
            opts.iou,
            &mut cfg.max_iou,
            opts.max_dist,
            "max_dist",
            "MOTChallenge boxes are matched by IoU; use --iou",
        ),
        Format::Positions => (
            opts.max_dist,
            &mut cfg.max_dist,
            opts.iou,
            "iou",
            "positions are matched by distance; use --max-dist",
        ),
    };
    if wrong.is_some() {
        return Err(EvalError::Config {
            field,
            message: hint.into(),
        });
    }
    *slot = gate.unwrap_or(*slot);
    let threshold = *slot;
    let mut acc = MotAccumulator::new(cfg)?;
    let (g, h) = match format {
        Format::MotChallenge => (
            read_motchallenge(gt, opts.min_confidence)?,
            read_motchallenge(hyp, opts.min_confidence)?,
        ),
        Format::Positions => (read_positions(gt)?, read_positions(hyp)?),
    };
    let want_identity = format == Format::Positions && g.has_names && h.has_names;
    if opts.target.is_some() && !want_identity {
        return Err(EvalError::Config {
            field: "target",
            message: "needs positions files with a `name` column in both".into(),
        });
    }
    let mut ident = if want_identity {
        Some(IdentityScorer::new(IdentityConfig {
            gate: cfg.max_dist,
            target: opts.target.clone(),
        })?)
    } else {
        None
    };
    if want_identity {
        // Every ground-truth row must be named for the identity metrics.
        if let Some(e) = g.frames.values().flatten().find(|e| e.name.is_none()) {
            return Err(perr(
                gt,
                e.line,
                "field `name` is empty (ground truth must name every person)",
            ));
        }
    }

    let mut frames: Vec<i64> = g.frames.keys().chain(h.frames.keys()).copied().collect();
    frames.sort_unstable();
    frames.dedup();
    let empty = Vec::new();
    let (mut oids, mut hids) = (Vec::new(), Vec::new());
    let (mut op, mut hp, mut ob, mut hb) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for f in frames {
        let ge = g.frames.get(&f).unwrap_or(&empty);
        let he = h.frames.get(&f).unwrap_or(&empty);
        oids.clear();
        hids.clear();
        op.clear();
        hp.clear();
        ob.clear();
        hb.clear();
        for e in ge {
            oids.push(e.id);
            match e.geometry {
                Geometry::Point(p) => op.push((e.id, p)),
                Geometry::Box(b) => ob.push((e.id, b)),
            }
        }
        for e in he {
            hids.push(e.id);
            match e.geometry {
                Geometry::Point(p) => hp.push((e.id, p)),
                Geometry::Box(b) => hb.push((e.id, b)),
            }
        }
        match format {
            Format::Positions => acc.update_points_at(f, &op, &hp)?,
            Format::MotChallenge => acc.update_boxes_at(f, &ob, &hb)?,
        };
        if let Some(s) = ident.as_mut() {
            let gp: Vec<(&str, Point2<f64>)> = ge
                .iter()
                .zip(&op)
                .map(|(e, p)| (e.name.as_deref().unwrap_or_default(), p.1))
                .collect();
            let ep: Vec<(Option<&str>, Point2<f64>)> = he
                .iter()
                .zip(&hp)
                .map(|(e, p)| (e.name.as_deref(), p.1))
                .collect();
            s.update(&gp, &ep).map_err(|e| EvalError::Io {
                path: gt.to_path_buf(),
                message: format!("frame {f}: {e}"),
            })?;
        }
    }
    Ok(EvalReport {
        format,
        threshold,
        gt_rows: g.rows,
        hyp_rows: h.rows,
        skipped_low_confidence: g.skipped_low_confidence + h.skipped_low_confidence,
        mot: acc.metrics(),
        identity: ident.map(|s| s.metrics()),
    })
}

impl EvalReport {
    /// One JSON object: py-motmetrics' metric names, then the identity metrics if any.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.mot).expect("metrics serialise");
        if let (Some(id), Some(obj)) = (&self.identity, v.as_object_mut()) {
            if let serde_json::Value::Object(m) = serde_json::to_value(id).expect("serialise") {
                obj.extend(m);
            }
        }
        v
    }

    /// A readable table.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let m = &self.mot;
        let pct = |v: f64| {
            if v.is_finite() {
                format!("{:.1} %", 100.0 * v)
            } else {
                "n/a".to_string()
            }
        };
        let num = |v: f64, unit: &str| {
            if v.is_finite() {
                format!("{v:.3}{unit}")
            } else {
                "n/a".to_string()
            }
        };
        let (gate, unit) = match self.format {
            Format::MotChallenge => (format!("1 - IoU <= {}", self.threshold), " (1 - IoU)"),
            Format::Positions => (format!("distance <= {} m", self.threshold), " m"),
        };
        let mut s = String::new();
        let _ = writeln!(s, "CLEAR-MOT and identity metrics (match when {gate})");
        let rows: Vec<(&str, String)> = vec![
            ("frames", m.num_frames.to_string()),
            (
                "objects (unique)",
                format!("{} ({})", m.num_objects, m.num_unique_objects),
            ),
            ("hypotheses", m.num_predictions.to_string()),
            ("MOTA", pct(m.mota)),
            ("MOTP", num(m.motp, unit)),
            ("IDF1", pct(m.idf1)),
            ("IDP / IDR", format!("{} / {}", pct(m.idp), pct(m.idr))),
            (
                "precision / recall",
                format!("{} / {}", pct(m.precision), pct(m.recall)),
            ),
            ("matches", m.num_matches.to_string()),
            ("ID switches", m.num_switches.to_string()),
            ("false positives", m.num_false_positives.to_string()),
            ("misses", m.num_misses.to_string()),
            ("fragmentations", m.num_fragmentations.to_string()),
            (
                "mostly tracked / partially / lost",
                format!(
                    "{} / {} / {}",
                    m.mostly_tracked, m.partially_tracked, m.mostly_lost
                ),
            ),
            (
                "transfer / ascend / migrate",
                format!("{} / {} / {}", m.num_transfer, m.num_ascend, m.num_migrate),
            ),
        ];
        for (k, v) in rows {
            let _ = writeln!(s, "  {k:<34} {v:>14}");
        }
        if let Some(id) = &self.identity {
            let _ = writeln!(s, "Identity (paper's metrics, gate {} m)", self.threshold);
            let rows: Vec<(String, String)> = vec![
                ("mean abs. error".into(), num(id.mean_abs_error_m, " m")),
                ("error coverage".into(), pct(id.error_coverage)),
                ("frames all correct".into(), pct(id.frames_all_correct)),
                (
                    "frames with incorrect person".into(),
                    pct(id.frames_incorrect),
                ),
                ("frames with missed person".into(), pct(id.frames_missed)),
            ];
            for (k, v) in rows {
                let _ = writeln!(s, "  {k:<34} {v:>14}");
            }
            if let Some(t) = &id.target {
                let _ = writeln!(s, "  target {}:", t.name);
                let _ = writeln!(
                    s,
                    "  {:<34} {:>14}",
                    "  correct",
                    pct(id.target_frames_correct)
                );
                let _ = writeln!(
                    s,
                    "  {:<34} {:>14}",
                    "  incorrect",
                    pct(id.target_frames_incorrect)
                );
                let _ = writeln!(
                    s,
                    "  {:<34} {:>14}",
                    "  missed",
                    pct(id.target_frames_missed)
                );
                let _ = writeln!(
                    s,
                    "  {:<34} {:>14}",
                    "  mean abs. error",
                    num(t.mean_abs_error_m, " m")
                );
            }
            for (n, p) in &id.per_person {
                let _ = writeln!(
                    s,
                    "  {:<34} {:>14}",
                    format!("{n}: correct / error"),
                    format!(
                        "{} / {}",
                        pct(p.correct as f64 / p.frames_present as f64),
                        num(p.mean_abs_error_m, " m")
                    )
                );
            }
        }
        if self.skipped_low_confidence > 0 {
            let _ = writeln!(
                s,
                "  ({} rows below the minimum confidence were skipped)",
                self.skipped_low_confidence
            );
        }
        s
    }
}
