//! The RGB-D camera: a 2.5D column renderer over the shared 2D ray caster.
//!
//! For each image column one 2D ray is cast (see [`crate::geom`]), against only the primitives
//! whose bearing interval covers the column; every hit is a vertical extrusion whose side covers
//! a row span given by the pinhole (`v = cy + fy (h_cam - z) / Z`), and whose top (when below the
//! camera) covers the rows between its entry and exit distances. Hits are drawn near to far into
//! a list of still-free row intervals, so each pixel is decided once; the remaining rows are
//! floor or ceiling, whose depth depends on the row only. The ray direction is scaled to a unit
//! forward component so the ray parameter is directly the optical depth `Z` that a RealSense
//! reports. This is exact for vertical extrusions.
//!
//! A pitched camera (the mount's `pitch_deg`) keeps the same scheme: a vertical plane through the
//! camera still holds one 2D ray's hits, the image line it projects to is slanted, and both the
//! vertical slope of a pixel's ray and the ratio of optical to forward depth depend on its row
//! only. The 2D rays are then cast in bins of lateral direction finer than a pixel and each pixel
//! reads the bin its ray falls in (at most half a bin, under half a pixel, off), with depth scaled
//! per row; the geometry is that of `idtrack_core::SensorMount::optical_to_base()`.

mod depth;
mod face;
mod noise;
mod projection;
mod raster;
mod spans;

pub use face::{FaceEpisode, FACE_WIDTH_M};
pub use raster::light_at;

use crate::faces::FaceSet;
use crate::geom::{Hit, Prim};
use crate::scenario::{CameraConfig, Lighting};
use crate::world::Person;
use idtrack_core::{BoundingBox, CameraInfo, DepthData, DepthImage, Pose2D, RgbImage, Stamp};
use noise::NoiseTables;
use projection::{Layout, RowGeom, Tilt};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use raster::RowState;
use spans::Span;

/// What the camera saw in one frame, beyond the images.
#[derive(Debug, Clone, Default)]
pub struct CameraFrame {
    pub rgb: Option<RgbImage>,
    pub depth: Option<DepthImage>,
    /// Per person: pixels showing any part of them.
    pub pixels: Vec<u32>,
    /// Per person: the face was pasted (facing, unoccluded, in view, large enough, photo present).
    pub face_visible: Vec<bool>,
    /// Per person: the face box in the image when `face_visible`.
    pub face_box: Vec<Option<BoundingBox>>,
    /// Per person: the face would have been pasted but no photo of this identity is available.
    pub face_missing: Vec<bool>,
}

/// Camera renderer with its reusable buffers. Rendering is two passes: per 2D ray bin (a column
/// when the camera is level), one ray cast gives a few row spans; then rows are rasterised in
/// memory order from a per-bin state that changes only where a span starts (no per-pixel ray
/// casting, sequential writes), and noise is added row by row from tables.
pub struct CameraRenderer {
    pub info: CameraInfo,
    cfg: CameraConfig,
    tilt: Tilt,
    rows: Vec<RowGeom>,
    /// Prefix sums over rows of pixels per bin (`1 / ratio`), for the ground-truth pixel counts.
    row_weight: Vec<f64>,
    /// One row of noiseless depth (metres), reused.
    depth: Vec<f32>,
    spans: Vec<Span>,
    /// Index of each bin's first span; spans of a bin are sorted by row and cover every row.
    col_start: Vec<usize>,
    /// Span starts below row 0 as `(bin, span)`, sorted by row; `ev_start[v]` is row v's first.
    events: Vec<(u32, u32)>,
    ev_start: Vec<u32>,
    hits: Vec<(usize, Hit)>,
    free: Vec<(i32, i32)>,
    free_next: Vec<(i32, i32)>,
    /// Per primitive: the bins it can cover this frame, inclusive (`(1, 0)`: none).
    prim_bins: Vec<(u32, u32)>,
    /// Per-bin state of the current row: side depth, plane constant, colour, floor flag.
    st: RowState,
    /// The state gathered per pixel of the current row (pitched camera only).
    gathered: RowState,
    noise: NoiseTables,
    hole_row: Vec<u8>,
    /// Lateral factor of each bin's ray, left positive (`-(u - cx) / fx` when level).
    bin_left: Vec<f64>,
    /// Wall time of the last frame's phases, ms: column pass, rasterise, faces, rgb noise, depth.
    pub phase_ms: [f32; 5],
}

impl CameraRenderer {
    pub fn new(cfg: &CameraConfig, rng: &mut ChaCha8Rng) -> CameraRenderer {
        let info = CameraInfo::from_hfov(cfg.width, cfg.height, cfg.hfov_deg.to_radians());
        let (w, h) = (cfg.width as usize, cfg.height as usize);
        let amp = cfg.rgb_noise.max(0.0).round() as i32;
        let Layout {
            tilt,
            rows,
            row_weight,
            bin_left,
        } = Layout::new(&info, cfg.mount.pitch_deg.to_radians());
        let pitched = tilt.pitched;
        let nb = tilt.n_bins;
        CameraRenderer {
            info,
            cfg: cfg.clone(),
            tilt,
            rows,
            row_weight,
            depth: vec![0.0; w],
            spans: Vec::with_capacity(nb * 8),
            col_start: vec![0; nb + 1],
            events: Vec::with_capacity(nb * 8),
            ev_start: vec![0; h + 1],
            hits: Vec::with_capacity(64),
            free: Vec::with_capacity(16),
            free_next: Vec::with_capacity(16),
            prim_bins: Vec::with_capacity(128),
            st: RowState::new(nb),
            gathered: if pitched {
                RowState::new(w)
            } else {
                RowState::default()
            },
            noise: NoiseTables::new(rng, amp),
            hole_row: vec![0; w],
            bin_left,
            phase_ms: [0.0; 5],
        }
    }

    /// The camera's downward tilt, radians (from the scenario's `camera.mount.pitch_deg`).
    pub fn pitch(&self) -> f64 {
        self.cfg.mount.pitch_deg.to_radians()
    }

    /// Render one frame. `cam` is the camera's planar pose in the world, `height` its height; the
    /// pitch comes from the camera's mount in the scenario.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        stamp: Stamp,
        cam: Pose2D,
        height: f64,
        room_height: f64,
        floor: [u8; 3],
        ceiling: [u8; 3],
        prims: &[Prim],
        people: &[Person],
        lighting: &Lighting,
        faces: &FaceSet,
        episodes: &mut [FaceEpisode],
        rng: &mut ChaCha8Rng,
    ) -> CameraFrame {
        let (w, h) = (self.cfg.width as usize, self.cfg.height as usize);
        let images = self.cfg.images;
        let mut weights = vec![0f64; people.len()];
        let t0 = std::time::Instant::now();
        self.column_pass(
            cam,
            height,
            prims,
            people,
            lighting,
            &mut weights,
            room_height,
            ceiling,
        );
        let pixels: Vec<u32> = weights.iter().map(|&x| x.round() as u32).collect();
        let t1 = std::time::Instant::now();
        let mut rgb = Vec::new();
        let mut depth = Vec::new();
        let mut seed = rng.gen::<u32>() | 1;
        if images {
            rgb = vec![0u8; w * h * 3];
            if self.cfg.depth {
                depth = vec![0u16; w * h];
            }
            self.rasterise(
                &mut rgb, &mut depth, &mut seed, cam, height, floor, lighting,
            );
        }
        let t2 = std::time::Instant::now();

        let (face_visible, face_box, face_missing) = self.paste_faces(
            &mut rgb, cam, height, people, lighting, faces, episodes, rng,
        );

        let mut frame = CameraFrame {
            rgb: None,
            depth: None,
            pixels,
            face_visible,
            face_box,
            face_missing,
        };
        let t3 = std::time::Instant::now();
        let mut t4 = t3;
        if images {
            self.add_rgb_noise(&mut rgb, &mut seed);
            t4 = std::time::Instant::now();
            frame.rgb = Some(RgbImage {
                stamp,
                width: w as u32,
                height: h as u32,
                data: rgb,
            });
            if self.cfg.depth {
                frame.depth = Some(DepthImage {
                    stamp,
                    width: w as u32,
                    height: h as u32,
                    data: DepthData::U16Mm(depth),
                });
            }
        }
        let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f32() * 1e3;
        self.phase_ms = [
            ms(t0, t1),
            ms(t1, t2),
            ms(t2, t3),
            ms(t3, t4),
            ms(t4, std::time::Instant::now()),
        ];
        frame
    }
}
