//! The camera's projection: pinhole rows of a level or pitched camera, and which 2D ray bin
//! each pixel reads.

use super::CameraRenderer;
use idtrack_core::CameraInfo;

/// Row geometry of a camera tilted by `pitch` about its x axis (positive looks down, as
/// `idtrack_core::SensorMount::pitch`). A pixel `(u, v)` with `a = (u - cx) / fx`,
/// `b = (v - cy) / fy` looks along `(a, b cos p + sin p, cos p - b sin p)` in the level frame
/// (right, down, forward). Both the vertical slope and the ratio of optical depth to forward
/// distance depend on the row only, so per row: optical depth `Z = t / zl` for a point at
/// forward distance `t`, `Z = k / dv` for a horizontal plane `k = fy (h_cam - z)` below, and the
/// pixel's horizontal ray has lateral factor `-a / zl`.
#[derive(Debug, Clone, Copy)]
pub(super) struct RowGeom {
    /// `fy * (b cos p + sin p)`: signed distance from the horizon in pixels (`v - cy` unpitched).
    pub(super) dv: f32,
    /// `1 / zl`, `zl = cos p - b sin p` (1 unpitched).
    pub(super) inv_zl: f32,
    pub(super) zl: f64,
    /// Bin spacing over pixel spacing in this row, `zl_max / zl` (>= 1).
    pub(super) ratio: f64,
    /// Pitched: pixel `u` reads bin `(bin_base + u * bin_step) >> 16`, i.e.
    /// `round(b0 + (u - cx) * ratio)` in 16.16 fixed point (fast, and the same everywhere).
    pub(super) bin_base: i64,
    pub(super) bin_step: i64,
}

/// How the 2D ray bins map to the image. Unpitched, bin `b` is column `b` (exact, the fast path);
/// pitched, bins are uniform in lateral factor, no coarser than a pixel in any row, and a pixel
/// reads bin `round(b0 + (u - cx) * ratio(v))`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tilt {
    pub(super) pitched: bool,
    pub(super) tan: f64,
    pub(super) cos: f64,
    pub(super) sin: f64,
    /// Bin of lateral factor 0 (`cx` unpitched) and bins per unit of lateral factor (`fx`).
    pub(super) b0: f64,
    pub(super) per_l: f64,
    pub(super) n_bins: usize,
}

/// The projection of one camera: per-row geometry, the 2D ray bins and their directions.
pub(super) struct Layout {
    pub(super) tilt: Tilt,
    pub(super) rows: Vec<RowGeom>,
    /// Prefix sums over rows of pixels per bin (`1 / ratio`).
    pub(super) row_weight: Vec<f64>,
    /// Lateral factor of each bin's ray, left positive.
    pub(super) bin_left: Vec<f64>,
}

impl Layout {
    /// The layout of a camera with intrinsics `info` tilted down by `pitch` radians.
    pub(super) fn new(info: &CameraInfo, pitch: f64) -> Layout {
        let (w, h) = (info.width as usize, info.height as usize);
        let (sin, cos) = pitch.sin_cos();
        let pitched = pitch != 0.0;
        let zl_of = |v: usize| {
            if pitched {
                cos - (v as f64 - info.cy) / info.fy * sin
            } else {
                1.0
            }
        };
        let zl_max = (0..h).map(zl_of).fold(f64::MIN, f64::max);
        let zl_min = (0..h).map(zl_of).fold(f64::MAX, f64::min);
        let b0_pitched = (info.cx * zl_max / zl_min).ceil() + 2.0;
        let rows: Vec<RowGeom> = (0..h)
            .map(|v| {
                let zl = zl_of(v);
                let dv = if pitched {
                    ((v as f64 - info.cy) * cos + info.fy * sin) as f32
                } else {
                    v as f32 - info.cy as f32
                };
                let ratio = zl_max / zl;
                RowGeom {
                    dv,
                    inv_zl: (1.0 / zl) as f32,
                    zl,
                    ratio,
                    bin_base: ((b0_pitched - info.cx * ratio + 0.5) * 65536.0).round() as i64,
                    bin_step: (ratio * 65536.0).round() as i64,
                }
            })
            .collect();
        let tilt = if pitched {
            // Bins as fine as a pixel in the row where they are densest (the largest zl), wide
            // enough for the row where the image is widest (the smallest zl), plus a margin.
            let per_l = info.fx * zl_max;
            let b0 = b0_pitched;
            Tilt {
                pitched,
                tan: pitch.tan(),
                cos,
                sin,
                b0,
                per_l,
                n_bins: 2 * b0 as usize + 1,
            }
        } else {
            Tilt {
                pitched,
                tan: 0.0,
                cos: 1.0,
                sin: 0.0,
                b0: info.cx,
                per_l: info.fx,
                n_bins: w,
            }
        };
        let bin_left = if pitched {
            (0..tilt.n_bins)
                .map(|b| (tilt.b0 - b as f64) / tilt.per_l)
                .collect()
        } else {
            (0..w).map(|u| -(u as f64 - info.cx) / info.fx).collect()
        };
        let mut row_weight = vec![0.0; h + 1];
        for v in 0..h {
            row_weight[v + 1] = row_weight[v] + 1.0 / rows[v].ratio;
        }
        Layout {
            tilt,
            rows,
            row_weight,
            bin_left,
        }
    }
}

impl CameraRenderer {
    /// Image row of a point `num = h_cam - z` metres below the camera at forward distance `t`.
    #[inline]
    pub(super) fn row_of(&self, num: f64, t: f64) -> f64 {
        let (fy, cy) = (self.info.fy, self.info.cy);
        if !self.tilt.pitched {
            return cy + fy * num / t;
        }
        // The slope s = num / t is tan(pitch + atan b): invert for b.
        let s = num / t;
        let den = 1.0 + s * self.tilt.tan;
        if den <= 1e-9 {
            // Beyond 90 degrees from the optical axis: off the image on that side.
            return if s < 0.0 {
                f64::NEG_INFINITY
            } else {
                f64::INFINITY
            };
        }
        cy + fy * (s - self.tilt.tan) / den
    }

    /// The 2D ray bin that pixel `(u, v)` reads.
    #[inline]
    pub(super) fn bin_of(&self, u: usize, v: usize) -> usize {
        if !self.tilt.pitched {
            return u;
        }
        let rg = &self.rows[v];
        (((rg.bin_base + u as i64 * rg.bin_step) >> 16).max(0) as usize).min(self.tilt.n_bins - 1)
    }

    /// Where a point `fwd_m` metres ahead (level), `right_m` to the right and `down_m` below the
    /// camera lands in the pitched optical frame: `(x, y, z)` (right, down, forward).
    #[inline]
    pub(super) fn level_to_optical(
        &self,
        right_m: f64,
        down_m: f64,
        fwd_m: f64,
    ) -> (f64, f64, f64) {
        let (c, s) = (self.tilt.cos, self.tilt.sin);
        (right_m, c * down_m - s * fwd_m, s * down_m + c * fwd_m)
    }
}
