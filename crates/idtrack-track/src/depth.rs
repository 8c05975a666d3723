//! Upper-body detector on depth images, after the RWTH detector SPENCER uses (Jafari et al., ICRA
//! 2014): points in a height corridor are grouped on the ground plane, and each group whose top is
//! a plausible head height is compared with a normalised depth template of head and shoulders.
//!
//! Unlike the original it has no fixed image size or encoding: the image is sampled with a stride
//! chosen from its width, depth may be `16UC1` millimetres or `32FC1` metres, and the template is
//! sampled in metric coordinates at the person, so the camera's resolution and field of view only
//! change how many pixels are looked at. The ground plane is the base frame's `z = 0`, placed by the
//! camera's [`SensorMount`] (height and pitch): on a wheeled robot on a flat floor that is exact and
//! avoids the failure mode of plane fitting in cluttered rooms.
//!
//! # Body model of the template
//! Metres, from the top of the head, an adult of average build (rounded from anthropometric tables,
//! e.g. DINED 1-99th percentile ranges): head an ellipsoid 0.16 wide, 0.20 deep and 0.23 high;
//! neck a cylinder of radius 0.06 down to the shoulders; torso an elliptic cylinder 0.46 wide
//! (bideltoid breadth) and 0.24 deep whose top (the shoulder line) is 0.27 below the head top at
//! the neck and drops by 0.10 towards the outer shoulders. The template stores, for each 5 cm cell
//! of a 0.80 x 0.75 m window, how far the body's front surface is behind its median depth
//! (clamped to [-0.3, 0.5] m, background = 0.5).

use idtrack_core::{CameraInfo, DepthImage, InputError, Modality, PersonDetection, SensorMount};
use nalgebra::{Point3, Vector2};
use serde::{Deserialize, Serialize};

/// Upper-body detector parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct UpperBodyConfig {
    /// Height corridor for the top of the head, metres above the ground (SPENCER: 1.0-2.1 m... as
    /// the issue states; children below 1 m are out of scope).
    pub min_height: f64,
    pub max_height: f64,
    /// Points below this height are ignored when grouping (legs, tables, chairs), metres.
    pub roi_min_z: f64,
    /// Detections only up to this range (depth noise of a D435 beyond ~7 m swamps the template).
    pub max_range: f64,
    pub min_range: f64,
    /// Ground grid cell for grouping, metres.
    pub cell_size: f64,
    /// The image is sampled with a stride so that about this many columns are used.
    pub target_columns: u32,
    /// Group footprint width limits (across the line of sight), metres.
    pub min_width: f64,
    pub max_width: f64,
    /// Template score in [0, 1] needed for a detection.
    pub min_score: f64,
}

impl UpperBodyConfig {
    /// Checks the parameters; an error names the field (`upper_body.<field>`).
    pub fn validate(&self, source: &str) -> Result<(), InputError> {
        let bad = |field: &str, msg: String| {
            Err(InputError::bad_field(
                source,
                format!("upper_body.{field}"),
                msg,
            ))
        };
        let finite = [
            ("min_height", self.min_height),
            ("max_height", self.max_height),
            ("roi_min_z", self.roi_min_z),
            ("max_range", self.max_range),
            ("min_range", self.min_range),
            ("cell_size", self.cell_size),
            ("min_width", self.min_width),
            ("max_width", self.max_width),
            ("min_score", self.min_score),
        ];
        for (field, v) in finite {
            if !v.is_finite() || v < 0.0 {
                return bad(field, format!("must be a number >= 0, got {v}"));
            }
        }
        let ordered = [
            ("min_height", self.min_height, "max_height", self.max_height),
            ("roi_min_z", self.roi_min_z, "max_height", self.max_height),
            ("min_range", self.min_range, "max_range", self.max_range),
            ("min_width", self.min_width, "max_width", self.max_width),
        ];
        for (field, lo, above, hi) in ordered {
            if lo >= hi {
                return bad(field, format!("must be below {above} ({hi}), got {lo}"));
            }
        }
        if self.cell_size == 0.0 {
            return bad("cell_size", "must be > 0".into());
        }
        if self.target_columns == 0 {
            return bad("target_columns", "must be >= 1".into());
        }
        if self.min_score > 1.0 {
            return bad(
                "min_score",
                format!("must be in [0, 1], got {}", self.min_score),
            );
        }
        Ok(())
    }
}

impl Default for UpperBodyConfig {
    fn default() -> Self {
        UpperBodyConfig {
            min_height: 1.0,
            max_height: 2.1,
            roi_min_z: 0.8,
            max_range: 7.0,
            min_range: 0.4,
            cell_size: 0.1,
            target_columns: 160,
            min_width: 0.15,
            max_width: 1.2,
            min_score: 0.6,
        }
    }
}

const CELL: f64 = 0.05;
const TW: usize = 16; // 0.80 m
const TH: usize = 15; // 0.75 m, starting 0.05 m above the head top
const BG: f64 = 0.5;
const FG_MIN: f64 = -0.3;

/// Front-surface offset of the body model at lateral offset `x` and depth `h` below the head top,
/// metres (negative: towards the camera), or `None` for background.
pub fn body_model_surface(x: f64, h: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    let mut take = |z: f64| best = Some(best.map_or(z, |b: f64| b.min(z)));
    // Head.
    let (a, b, c) = (0.08, 0.10, 0.115);
    let e = (x / a).powi(2) + ((h - c) / c).powi(2);
    if e <= 1.0 {
        take(-b * (1.0 - e).sqrt());
    }
    // Neck.
    if x.abs() <= 0.06 && (0.2..=0.32).contains(&h) {
        take(-0.06 * (1.0 - (x / 0.06).powi(2)).max(0.0).sqrt());
    }
    // Torso with sloping shoulders.
    let hw = 0.23;
    if x.abs() <= hw {
        let top = 0.27 + 0.10 * (x / hw).powi(2);
        if h >= top {
            take(-0.12 * (1.0 - (x / hw).powi(2)).max(0.0).sqrt());
        }
    }
    best
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    *v.select_nth_unstable_by(m, |a, b| a.total_cmp(b)).1
}

/// Normalise a grid of depths (`None` = background/no return): subtract the median of the
/// foreground and clamp.
fn normalise(cells: &[Option<f64>]) -> Vec<f64> {
    let mut fg: Vec<f64> = cells.iter().flatten().copied().collect();
    let m = median(&mut fg);
    cells
        .iter()
        .map(|c| c.map_or(BG, |d| (d - m).clamp(FG_MIN, BG)))
        .collect()
}

/// The normalised head-and-shoulders template, row-major `TH x TW`.
pub fn template() -> Vec<f64> {
    let cells: Vec<Option<f64>> = (0..TH * TW)
        .map(|i| {
            let (r, c) = (i / TW, i % TW);
            let x = (c as f64 + 0.5 - TW as f64 / 2.0) * CELL;
            let h = (r as f64 + 0.5) * CELL - 0.05;
            body_model_surface(x, h)
        })
        .collect();
    normalise(&cells)
}

/// The upper-body detector.
#[derive(Debug, Clone)]
pub struct UpperBodyDetector {
    pub config: UpperBodyConfig,
    template: Vec<f64>,
}

struct Pt {
    base: Point3<f64>,
    depth: f64,
    area: f64,
    /// Image row: a group with a point in the first row goes on above the image.
    v: u32,
}

impl UpperBodyDetector {
    pub fn new(config: UpperBodyConfig) -> Self {
        UpperBodyDetector {
            config,
            template: template(),
        }
    }

    /// Detects people in `depth`; detections are in the base frame, `z` is the head centre height.
    /// A wrong buffer size, or intrinsics that do not match the image, is an error naming `source`.
    pub fn detect(
        &self,
        depth: &DepthImage,
        info: &CameraInfo,
        mount: &SensorMount,
        source: &str,
    ) -> Result<Vec<PersonDetection>, InputError> {
        depth.validate(source)?;
        info.validate(source)?;
        if info.width != depth.width || info.height != depth.height {
            return Err(InputError::bad_field(
                source,
                "width/height",
                format!(
                    "depth image is {}x{} but camera info says {}x{}",
                    depth.width, depth.height, info.width, info.height
                ),
            ));
        }
        let cfg = &self.config;
        let t = mount.optical_to_base();
        let tinv = t.inverse();
        let stride = (depth.width / cfg.target_columns.max(1)).max(1);
        let mut pts: Vec<Pt> = Vec::new();
        let z_top = cfg.max_height + 0.15;
        for v in (0..depth.height).step_by(stride as usize) {
            for u in (0..depth.width).step_by(stride as usize) {
                let Some(d) = depth.metres(u, v) else {
                    continue;
                };
                let d = d as f64;
                if d < cfg.min_range || d > cfg.max_range + 0.5 {
                    continue;
                }
                let p = t * info.unproject(u as f64, v as f64, d);
                if p.z < cfg.roi_min_z || p.z > z_top {
                    continue;
                }
                let px = d * stride as f64 / info.fx;
                pts.push(Pt {
                    base: p,
                    depth: d,
                    area: px * px,
                    v,
                });
            }
        }
        if pts.is_empty() {
            return Ok(vec![]);
        }
        // Ground grid and connected components (8-neighbourhood).
        let cs = cfg.cell_size;
        let key = |p: &Point3<f64>| ((p.x / cs).floor() as i64, (p.y / cs).floor() as i64);
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for p in &pts {
            let (i, j) = key(&p.base);
            x0 = x0.min(i);
            y0 = y0.min(j);
            x1 = x1.max(i);
            y1 = y1.max(j);
        }
        let (gw, gh) = ((x1 - x0 + 1) as usize, (y1 - y0 + 1) as usize);
        let mut area = vec![0.0f64; gw * gh];
        let cell_of: Vec<usize> = pts
            .iter()
            .map(|p| {
                let (i, j) = key(&p.base);
                (i - x0) as usize * gh + (j - y0) as usize
            })
            .collect();
        for (p, &c) in pts.iter().zip(&cell_of) {
            area[c] += p.area;
        }
        // A cell needs a little surface (rejects single noisy pixels).
        let min_cell_area = 0.002;
        let mut comp = vec![usize::MAX; gw * gh];
        let mut ncomp = 0;
        let mut stack = Vec::new();
        for start in 0..gw * gh {
            if area[start] < min_cell_area || comp[start] != usize::MAX {
                continue;
            }
            comp[start] = ncomp;
            stack.push(start);
            while let Some(c) = stack.pop() {
                let (ci, cj) = ((c / gh) as i64, (c % gh) as i64);
                for di in -1..=1 {
                    for dj in -1..=1 {
                        let (ni, nj) = (ci + di, cj + dj);
                        if ni < 0 || nj < 0 || ni >= gw as i64 || nj >= gh as i64 {
                            continue;
                        }
                        let n = ni as usize * gh + nj as usize;
                        if area[n] >= min_cell_area && comp[n] == usize::MAX {
                            comp[n] = ncomp;
                            stack.push(n);
                        }
                    }
                }
            }
            ncomp += 1;
        }
        let mut groups: Vec<Vec<usize>> = vec![Vec::new(); ncomp];
        for (i, &c) in cell_of.iter().enumerate() {
            if comp[c] != usize::MAX {
                groups[comp[c]].push(i);
            }
        }
        let mut out = Vec::new();
        for g in groups {
            if let Some(det) = self.check_group(&pts, &g, depth, info, &tinv) {
                out.push(det);
            }
        }
        Ok(out)
    }

    fn check_group(
        &self,
        pts: &[Pt],
        g: &[usize],
        depth: &DepthImage,
        info: &CameraInfo,
        tinv: &nalgebra::Isometry3<f64>,
    ) -> Option<PersonDetection> {
        let cfg = &self.config;
        if g.len() < 8 {
            return None;
        }
        let mut zs: Vec<f64> = g.iter().map(|&i| pts[i].base.z).collect();
        zs.sort_by(|a, b| b.total_cmp(a));
        let top = zs[(zs.len() / 50).min(zs.len() - 1)];
        if top < cfg.min_height || top > cfg.max_height {
            return None;
        }

        // Head: points within 0.2 m of the top.
        let head: Vec<&Pt> = g
            .iter()
            .map(|&i| &pts[i])
            .filter(|p| p.base.z >= top - 0.2)
            .collect();
        if head.is_empty() {
            return None;
        }
        let hc = head.iter().fold(Vector2::zeros(), |a, p| {
            a + Vector2::new(p.base.x, p.base.y)
        }) / head.len() as f64;
        let range = hc.norm();
        if range > cfg.max_range || range < cfg.min_range {
            return None;
        }
        // Width across the line of sight.
        let dir = hc / range.max(1e-9);
        let perp = Vector2::new(-dir.y, dir.x);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for &i in g {
            let p = &pts[i].base;
            let l = perp.dot(&Vector2::new(p.x, p.y));
            lo = lo.min(l);
            hi = hi.max(l);
        }
        let width = hi - lo;
        if width < cfg.min_width || width > cfg.max_width {
            return None;
        }
        // A group that reaches the image's top row goes on above it: its "top" is the image edge,
        // not a head, so the template cannot tell a person from a pillar or a door frame (in exp4
        // a robot following people to the screened corner stood for 20 s in front of the pillar
        // there, following it as the closest person; it was 0.3 m wide alone, wider with the
        // screen's end). People that close (within about 1 m of a level D435 at 1.2 m) are left
        // to the laser, which sees legs at that range best.
        if g.iter().any(|&i| pts[i].v == 0) {
            return None;
        }
        // Template: sample the depth image at metric cell centres on a plane through the head,
        // perpendicular to the line of sight; try small shifts and keep the best.
        let mut best = f64::MIN;
        let mut cells = vec![None; TW * TH];
        let mut fg_depths: Vec<f64> = head.iter().map(|p| p.depth).collect();
        let head_depth = median(&mut fg_depths);
        for dc in -2i32..=2 {
            for dr in -1i32..=1 {
                for (i, cell) in cells.iter_mut().enumerate() {
                    let (r, c) = ((i / TW) as f64, (i % TW) as f64);
                    let lat = (c + 0.5 - TW as f64 / 2.0 + dc as f64 * 0.5) * CELL;
                    let h = (r + 0.5 + dr as f64 * 0.5) * CELL - 0.05;
                    let q = hc + perp * lat;
                    let p3 = tinv * Point3::new(q.x, q.y, top - h);
                    *cell = info.project(&p3).and_then(|(u, v)| {
                        if u < 0.0 || v < 0.0 {
                            return None;
                        }
                        let d = depth.metres(u.round() as u32, v.round() as u32)? as f64;
                        // Far behind the head is background.
                        (d < head_depth + BG).then_some(d)
                    });
                }
                let m = normalise(&cells);
                let err: f64 = m
                    .iter()
                    .zip(&self.template)
                    .map(|(a, b)| (a - b).abs())
                    .sum::<f64>()
                    / (TW * TH) as f64;
                best = best.max(1.0 - err / (BG - FG_MIN) * 2.0);
            }
        }
        if best < cfg.min_score {
            return None;
        }
        Some(PersonDetection {
            stamp: depth.stamp,
            x: hc.x,
            y: hc.y,
            z: top - 0.115,
            confidence: best.clamp(0.0, 1.0),
            modality: Modality {
                laser: false,
                depth: true,
            },
        })
    }
}

impl Default for UpperBodyDetector {
    fn default() -> Self {
        Self::new(UpperBodyConfig::default())
    }
}
