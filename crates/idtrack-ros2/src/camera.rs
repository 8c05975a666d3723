//! The camera in the live node: camera info and the camera's mount, depth into the pipeline on
//! the main thread, colour images to the face worker ([`crate::face_worker`]) and its faces
//! into the fusion; what was skipped, counted by kind, and the `idtrack: camera` status.

use crate::face_worker::{Done, Job, Outcome};
use crate::handler::Handler;
use crate::latency::{Latency, Quantiles};
use crate::msg::{CameraInfo, DiagnosticStatus, Image, ImageProblem, KeyValue};
use idtrack_core::{optical_to_body, SensorMessage, UNKNOWN};
use idtrack_pipeline::frames::mount_from_iso;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// The status's name on `/diagnostics`.
pub const CAMERA_STATUS: &str = "idtrack: camera";

/// A camera that sent images and then none for this long is reported frozen (WARN).
pub const FROZEN_AFTER: Duration = Duration::from_secs(1);

/// Encodings named in the counts at most (a sender cycling through made-up names cannot grow
/// the map); the rest are counted under the last entry's total only.
const MAX_ENCODINGS: usize = 8;

/// What came on the camera topics and what became of it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CameraCounts {
    /// Colour images taken from DDS (decodable or not).
    pub images_received: u64,
    /// Colour images handed to the face worker.
    pub images_offered: u64,
    /// Colour images the worker ran the face networks on.
    pub images_recognised: u64,
    /// Colour images replaced in the worker's slot by a newer one before it took them.
    pub stale_images_dropped: u64,
    /// Colour images before any camera info (the faces could not be placed).
    pub images_before_camera_info: u64,
    /// Colour images of an encoding other than rgb8/bgr8.
    pub images_wrong_encoding: u64,
    /// Colour images over `max_image_pixels`.
    pub images_oversized: u64,
    /// Colour images whose sizes disagree, a bad stamp or byte order, undecodable ones.
    pub images_bad: u64,
    /// Images the face networks failed on.
    pub recognition_failures: u64,
    pub faces: u64,
    pub named_faces: u64,
    pub depth_received: u64,
    /// Depth images skipped (wrong encoding, oversized, bad sizes, undecodable).
    pub depth_skipped: u64,
    pub camera_info_received: u64,
    pub camera_info_skipped: u64,
}

impl CameraCounts {
    pub fn images_skipped(&self) -> u64 {
        self.images_wrong_encoding + self.images_oversized + self.images_bad
    }
}

impl std::fmt::Display for CameraCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} colour images received ({} recognised, {} dropped stale, {} before camera info, \
             {} skipped: {} wrong encoding, {} oversized, {} bad), {} faces ({} named), {} \
             recognition failures, {} depth images ({} skipped), {} camera infos ({} skipped)",
            self.images_received,
            self.images_recognised,
            self.stale_images_dropped,
            self.images_before_camera_info,
            self.images_skipped(),
            self.images_wrong_encoding,
            self.images_oversized,
            self.images_bad,
            self.faces,
            self.named_faces,
            self.recognition_failures,
            self.depth_received,
            self.depth_skipped,
            self.camera_info_received,
            self.camera_info_skipped
        )
    }
}

/// The camera side of the handler.
#[derive(Debug, Clone, Default)]
pub struct CameraState {
    pub counts: CameraCounts,
    /// Skipped encodings by name (colour and depth), at most [`MAX_ENCODINGS`] names.
    pub encodings: BTreeMap<String, u64>,
    /// Each colour image taken from DDS to its faces in the fusion (wall clock).
    pub image_latency: Latency,
    /// Time in the face networks, per image.
    pub face_time: Latency,
    /// Each depth image's decoding and tracker update on the main thread.
    pub depth_time: Latency,
    /// The frame whose `/tf_static` mount the camera uses, once found.
    pub mount_frame: Option<String>,
    /// When the last colour image came (the freeze check).
    pub last_image: Option<Instant>,
    /// Where the face networks are: `off`, `loading`, `ready` (the worker says so).
    pub faces_state: &'static str,
    last_report: CameraCounts,
    last_report_at: Option<Instant>,
}

impl CameraState {
    fn skipped(&mut self, p: &ImageProblem, depth: bool) {
        let c = &mut self.counts;
        if depth {
            c.depth_skipped += 1;
        } else {
            match p {
                ImageProblem::Encoding { .. } => c.images_wrong_encoding += 1,
                ImageProblem::Oversized(_) => c.images_oversized += 1,
                ImageProblem::BadField(_) => c.images_bad += 1,
            }
        }
        if let ImageProblem::Encoding { encoding, .. } = p {
            let n = self.encodings.len();
            if let Some(v) = self.encodings.get_mut(encoding) {
                *v += 1;
            } else if n < MAX_ENCODINGS {
                self.encodings.insert(encoding.clone(), 1);
            }
        }
    }

    /// Whether the camera sent images and has stopped (`now` minus the last one over
    /// [`FROZEN_AFTER`]).
    pub fn frozen(&self, now: Instant) -> Option<Duration> {
        let age = now.duration_since(self.last_image?);
        (age > FROZEN_AFTER).then_some(age)
    }

    /// The `idtrack: camera` status: WARN when the camera froze or images were skipped since
    /// the last report (stale drops are the design, not a fault: counted, not warned about).
    pub fn status(&mut self, now: Instant, scan_latency: Quantiles) -> DiagnosticStatus {
        let (c, l) = (self.counts, self.last_report);
        self.last_report = c;
        let period_s = self
            .last_report_at
            .replace(now)
            .map_or(0.0, |t| now.duration_since(t).as_secs_f64());
        let per_s = |n: u64, l: u64| {
            if period_s > 0.0 {
                format!("{:.1}", n.saturating_sub(l) as f64 / period_s)
            } else {
                "0.0".into()
            }
        };
        let mut warn = Vec::new();
        if let Some(age) = self.frozen(now) {
            warn.push(format!("no colour image for {:.1} s", age.as_secs_f64()));
        }
        for (what, n, last) in [
            ("images skipped", c.images_skipped(), l.images_skipped()),
            ("depth images skipped", c.depth_skipped, l.depth_skipped),
            (
                "camera infos skipped",
                c.camera_info_skipped,
                l.camera_info_skipped,
            ),
            (
                "recognition failures",
                c.recognition_failures,
                l.recognition_failures,
            ),
        ] {
            if n > last {
                warn.push(format!("{what} {}", n - last));
            }
        }
        let (level, message) = if warn.is_empty() {
            (DiagnosticStatus::OK, "ok".to_string())
        } else {
            (DiagnosticStatus::WARN, warn.join(", "))
        };
        let n = |k: &str, v: u64| KeyValue {
            key: k.into(),
            value: v.to_string(),
        };
        let ms = |k: &str, us: u64| KeyValue {
            key: k.into(),
            value: format!("{:.3}", us as f64 / 1000.0),
        };
        let image = self.image_latency.quantiles();
        let depth = self.depth_time.quantiles();
        let mut values = vec![
            KeyValue {
                key: "face networks".into(),
                value: if self.faces_state.is_empty() {
                    "off"
                } else {
                    self.faces_state
                }
                .into(),
            },
            KeyValue {
                key: "images per s".into(),
                value: per_s(c.images_received, l.images_received),
            },
            KeyValue {
                key: "images recognised per s".into(),
                value: per_s(c.images_recognised, l.images_recognised),
            },
            KeyValue {
                key: "depth images per s".into(),
                value: per_s(c.depth_received, l.depth_received),
            },
            n("images received", c.images_received),
            n("images recognised", c.images_recognised),
            n("stale images dropped", c.stale_images_dropped),
            n("images before camera info", c.images_before_camera_info),
            n("images skipped", c.images_skipped()),
            n("images skipped: wrong encoding", c.images_wrong_encoding),
            n("images skipped: oversized", c.images_oversized),
            n("images skipped: bad", c.images_bad),
            n("recognition failures", c.recognition_failures),
            n("faces", c.faces),
            n("named faces", c.named_faces),
            n("depth images received", c.depth_received),
            n("depth images skipped", c.depth_skipped),
            n("camera infos received", c.camera_info_received),
            n("camera infos skipped", c.camera_info_skipped),
            ms("scan to people p50 ms", scan_latency.p50_us),
            ms("scan to people p99 ms", scan_latency.p99_us),
            ms("image to faces p50 ms", image.p50_us),
            ms("image to faces p99 ms", image.p99_us),
            ms("depth p50 ms", depth.p50_us),
            ms("depth p99 ms", depth.p99_us),
            KeyValue {
                key: "seconds since last image".into(),
                value: self.last_image.map_or("never".into(), |t| {
                    format!("{:.1}", now.duration_since(t).as_secs_f64())
                }),
            },
            KeyValue {
                key: "camera mount".into(),
                value: self
                    .mount_frame
                    .as_ref()
                    .map_or("config".into(), |f| format!("tf {f}")),
            },
        ];
        for (e, k) in &self.encodings {
            values.push(n(&format!("images skipped: encoding {e}"), *k));
        }
        DiagnosticStatus {
            level,
            name: CAMERA_STATUS.into(),
            message,
            hardware_id: String::new(),
            values,
        }
    }
}

impl Handler {
    fn camera_topic(&self, which: u8) -> String {
        let c = &self.settings.camera;
        match which {
            0 => c.image_topic.clone(),
            1 => c.depth_topic.clone(),
            _ => c.camera_info_topic.clone(),
        }
    }

    /// The camera's mount from the transform tree (`base_frame` <- `frame_id`, an optical
    /// frame as REP 103 has images in), once it holds it; looked up until found.
    fn camera_mount_from_tf(&mut self, frame_id: &str, stamp: idtrack_core::Stamp) {
        if !self.settings.camera.camera_from_tf
            || frame_id.is_empty()
            || self.camera.mount_frame.as_deref() == Some(frame_id)
        {
            return;
        }
        let base = self.pipeline.frames().config().base_frame.clone();
        if let Ok(t) = self.pipeline.frames().tf().lookup(&base, frame_id, stamp) {
            let body = t * optical_to_body().inverse();
            self.pipeline.set_camera_mount(mount_from_iso(&body));
            self.camera.mount_frame = Some(frame_id.into());
        }
    }

    /// One camera info: the intrinsics into the pipeline, or skipped and counted.
    pub fn on_camera_info(&mut self, msg: &CameraInfo) {
        self.camera.counts.camera_info_received += 1;
        let topic = self.camera_topic(2);
        match msg.to_intrinsics(&topic) {
            Ok(info) => {
                let stamp = msg.header.stamp.to_stamp().unwrap_or_default();
                self.camera_mount_from_tf(&msg.header.frame_id, stamp);
                self.pipeline
                    .on_message(&SensorMessage::CameraInfo { stamp, info });
            }
            Err(e) => {
                self.camera.counts.camera_info_skipped += 1;
                self.note(format!("camera info skipped: {e}"));
            }
        }
    }

    /// One depth image into the pipeline (the upper-body detector's input), or skipped and
    /// counted; its cost is timed.
    pub fn on_depth(&mut self, msg: &Image) {
        let t = Instant::now();
        self.camera.counts.depth_received += 1;
        let topic = self.camera_topic(1);
        match msg.to_depth(&topic, self.settings.camera.max_image_pixels) {
            Ok(d) => {
                let before = self.pipeline.errors.bad_depth;
                self.pipeline.on_message(&SensorMessage::Depth(d));
                if self.pipeline.errors.bad_depth != before {
                    self.camera.counts.depth_skipped += 1;
                    let e = self.pipeline.errors.last_error.clone().unwrap_or_default();
                    self.note(format!("{topic}: depth image skipped: {e}"));
                }
            }
            Err(p) => {
                self.camera.skipped(&p, true);
                self.note(format!("depth image skipped: {p}"));
            }
        }
        self.camera.depth_time.record(t.elapsed());
    }

    /// A depth or colour image that did not decode.
    pub fn undecodable_image(&mut self, depth: bool, why: &str) {
        let c = &mut self.camera.counts;
        if depth {
            c.depth_received += 1;
            c.depth_skipped += 1;
        } else {
            c.images_received += 1;
            c.images_bad += 1;
        }
        let topic = self.camera_topic(if depth { 1 } else { 0 });
        self.note(format!("{topic}: undecodable image: {why}"));
    }

    /// A camera info that did not decode.
    pub fn undecodable_camera_info(&mut self, why: &str) {
        self.camera.counts.camera_info_received += 1;
        self.camera.counts.camera_info_skipped += 1;
        let topic = self.camera_topic(2);
        self.note(format!("{topic}: undecodable camera info: {why}"));
    }

    /// One colour image: the job for the face worker, or `None` (counted) before any camera
    /// info.
    pub fn on_colour(&mut self, image: Image, received: Instant) -> Option<Job> {
        self.camera.counts.images_received += 1;
        self.camera.last_image = Some(received);
        let stamp = image.header.stamp.to_stamp().unwrap_or_default();
        self.camera_mount_from_tf(&image.header.frame_id, stamp);
        let Some(camera) = self.pipeline.camera().copied() else {
            self.camera.counts.images_before_camera_info += 1;
            return None;
        };
        // Bad images are counted here, not in the worker: one the worker has no time for
        // would otherwise be dropped as stale, uncounted, and an oversized one never queued.
        let topic = self.settings.camera.image_topic.clone();
        if let Err(p) = image.check_colour(&topic, self.settings.camera.max_image_pixels) {
            self.camera.skipped(&p, false);
            self.note(format!("colour image skipped: {p}"));
            return None;
        }
        self.camera.counts.images_offered += 1;
        Some(Job {
            image,
            camera,
            received,
        })
    }

    /// A result of the face worker: the faces into the fusion (matched there by their image's
    /// stamp), or the failure counted.
    pub fn on_face_result(&mut self, done: Done) {
        match done.outcome {
            Outcome::Faces { stamp, faces, busy } => {
                let c = &mut self.camera.counts;
                c.images_recognised += 1;
                c.faces += faces.len() as u64;
                c.named_faces += faces.iter().filter(|f| f.name != UNKNOWN).count() as u64;
                self.pipeline.on_faces(stamp, &faces);
                self.camera.face_time.record(busy);
                self.camera.image_latency.record(done.received.elapsed());
            }
            Outcome::Bad(p) => {
                self.camera.skipped(&p, false);
                self.note(format!("colour image skipped: {p}"));
            }
            Outcome::Unavailable(_) => {} // the loop stops on it
            Outcome::Ready => self.camera.faces_state = "ready",
            Outcome::Failed { stamp, error } => {
                self.camera.counts.recognition_failures += 1;
                self.note(format!(
                    "face recognition failed on the image of {:.3} s: {error}",
                    stamp.secs_f64()
                ));
            }
        }
    }
}
