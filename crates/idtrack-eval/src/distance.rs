//! Gated distance matrices with py-motmetrics' arithmetic, so the same input gives bit-identical
//! distances (and therefore the same matches) on both sides.
//!
//! A matrix is row-major `objects x hypotheses`; `NaN` means "cannot be paired".

use idtrack_core::BoundingBox;
use nalgebra::Point2;

/// Euclidean ground-plane distances in metres; pairs farther than `max_dist` are `NaN`.
///
/// py-motmetrics' `norm2squared_matrix` returns *squared* distances; we gate the squared distance
/// exactly as `np.sqrt(norm2squared_matrix(o, h, max_d2=max_dist**2))` does (which is also what
/// `compare_to_groundtruth(..., 'euc', distth=max_dist)` computes), so MOTP is the mean distance of
/// the matches in metres. A pair exactly at `max_dist` can be matched.
pub fn euclidean_matrix(objs: &[Point2<f64>], hyps: &[Point2<f64>], max_dist: f64) -> Vec<f64> {
    let max_d2 = max_dist * max_dist;
    let mut out = Vec::with_capacity(objs.len() * hyps.len());
    for o in objs {
        for h in hyps {
            let dx = o.x - h.x;
            let dy = o.y - h.y;
            let d2 = dx * dx + dy * dy;
            out.push(if d2 > max_d2 { f64::NAN } else { d2.sqrt() });
        }
    }
    out
}

/// `1 - IoU` for image boxes; pairs with `1 - IoU > max_iou` are `NaN` (py-motmetrics
/// `iou_matrix(objs, hyps, max_iou)`; MOTChallenge uses `max_iou = 0.5`, i.e. IoU >= 0.5).
pub fn iou_matrix(objs: &[BoundingBox], hyps: &[BoundingBox], max_iou: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(objs.len() * hyps.len());
    for o in objs {
        for h in hyps {
            let d = 1.0 - box_iou(o, h);
            out.push(if d > max_iou { f64::NAN } else { d });
        }
    }
    out
}

/// IoU computed in the same order of operations as `motmetrics.distances.boxiou`.
pub fn box_iou(a: &BoundingBox, b: &BoundingBox) -> f64 {
    let (a0x, a0y, a1x, a1y) = (a.x, a.y, a.x + a.w, a.y + a.h);
    let (b0x, b0y, b1x, b1y) = (b.x, b.y, b.x + b.w, b.y + b.h);
    let ix = (a1x.min(b1x) - a0x.max(b0x)).max(0.0);
    let iy = (a1y.min(b1y) - a0y.max(b0y)).max(0.0);
    let i_vol = ix * iy;
    if i_vol == 0.0 {
        return 0.0;
    }
    let a_vol = (a1x - a0x).max(0.0) * (a1y - a0y).max(0.0);
    let b_vol = (b1x - b0x).max(0.0) * (b1y - b0y).max(0.0);
    i_vol / (a_vol + b_vol - i_vol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euclidean_gate_is_inclusive() {
        let o = [Point2::new(0.0, 0.0)];
        let h = [
            Point2::new(0.5, 0.0),
            Point2::new(3.0, 4.0),
            Point2::new(0.8, 0.0),
        ];
        let d = euclidean_matrix(&o, &h, 5.0);
        assert_eq!(d[0], 0.5);
        assert_eq!(d[1], 5.0);
        let d = euclidean_matrix(&o, &h, 0.75);
        assert_eq!(d[0], 0.5);
        assert!(d[1].is_nan() && d[2].is_nan());
    }

    #[test]
    fn iou_distance() {
        let a = BoundingBox {
            x: 0.0,
            y: 0.0,
            w: 2.0,
            h: 2.0,
        };
        let b = BoundingBox {
            x: 1.0,
            y: 0.0,
            w: 2.0,
            h: 2.0,
        };
        let far = BoundingBox { x: 10.0, ..a };
        let d = iou_matrix(&[a], &[a, b, far], 0.7);
        assert_eq!(d[0], 0.0);
        assert!((d[1] - (1.0 - 2.0 / 6.0)).abs() < 1e-15);
        assert!(d[2].is_nan());
        assert!(iou_matrix(&[a], &[b], 0.5)[0].is_nan());
        assert!((box_iou(&a, &b) - a.iou(&b)).abs() < 1e-15);
    }
}
