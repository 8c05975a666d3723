//! The face networks on their own thread, so the laser path never waits on them.
//!
//! The main loop hands over each colour image through a one-slot mailbox: an image the worker
//! has not taken yet when a newer one comes is dropped (counted as stale), so the worker always
//! works on the newest view and nothing queues up behind a slow network. Results come back over
//! a bounded channel, stamped with their image's stamp, for the pipeline's fusion to match by
//! stamp ([`idtrack_pipeline::Pipeline::on_faces`]). Memory is one image in the slot, one in the
//! worker's hands and the channel's few results.

use crate::msg::{Image, ImageProblem};
use idtrack_core::{FaceObservation, Stamp};
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::FaceSource;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A face source that may run on another thread.
pub type SendFaceSource = Box<dyn FaceSource + Send>;

/// Makes the face source, on the worker thread: loading the networks and enrolling a gallery
/// takes seconds, which the laser path must not wait for.
pub type FaceSourceFactory = Box<dyn FnOnce() -> anyhow::Result<SendFaceSource> + Send>;

/// One colour image for the worker, as received: decoding it is the worker's job too.
pub struct Job {
    pub image: Image,
    pub camera: CameraGeometry,
    /// When the main loop took it from DDS.
    pub received: Instant,
}

/// What the worker made of one image.
pub enum Outcome {
    Faces {
        stamp: Stamp,
        faces: Vec<FaceObservation>,
        /// Time in the face networks.
        busy: Duration,
    },
    /// The image did not convert (counted by kind).
    Bad(ImageProblem),
    /// The face source failed on it.
    Failed { stamp: Stamp, error: String },
    /// The face source could not be made: the node cannot name anyone.
    Unavailable(String),
    /// The face source is made: images are recognised from now on.
    Ready,
}

/// The worker's answer for one image, with the image's receive time.
pub struct Done {
    pub outcome: Outcome,
    pub received: Instant,
}

#[derive(Default)]
struct Slot {
    job: Option<Job>,
    closed: bool,
}

/// The main loop's end of the worker.
pub struct FaceWorker {
    slot: Arc<(Mutex<Slot>, Condvar)>,
    results: Receiver<Done>,
    thread: Option<JoinHandle<()>>,
    /// Set once the face source is made (or failed): before, stopping does not wait for it.
    made: Arc<AtomicBool>,
}

/// Results the channel holds before the worker waits for the main loop (which drains it every
/// wake-up; a result is a few faces, not an image).
const RESULTS: usize = 8;

impl FaceWorker {
    /// Starts the worker, which first makes its face source; images bigger than `max_pixels`
    /// are refused. `wake` runs after each result is sent (it wakes the main loop's poll).
    pub fn start(
        make: FaceSourceFactory,
        colour_topic: String,
        max_pixels: u64,
        wake: impl Fn() + Send + 'static,
    ) -> std::io::Result<Self> {
        let slot = Arc::new((Mutex::new(Slot::default()), Condvar::new()));
        let (tx, results): (SyncSender<Done>, _) = mpsc::sync_channel(RESULTS);
        let theirs = slot.clone();
        let made = Arc::new(AtomicBool::new(false));
        let made_theirs = made.clone();
        let thread = std::thread::Builder::new()
            .name("idtrack-faces".into())
            .spawn(move || {
                let made = make();
                made_theirs.store(true, Ordering::Release);
                let mut source = match made {
                    Ok(s) => {
                        let ready = Done {
                            outcome: Outcome::Ready,
                            received: Instant::now(),
                        };
                        if tx.send(ready).is_err() {
                            return;
                        }
                        wake();
                        s
                    }
                    Err(e) => {
                        let _ = tx.send(Done {
                            outcome: Outcome::Unavailable(format!("{e:#}")),
                            received: Instant::now(),
                        });
                        wake();
                        return;
                    }
                };
                while let Some(job) = take(&theirs) {
                    let outcome = recognise(source.as_mut(), &job, &colour_topic, max_pixels);
                    let done = Done {
                        outcome,
                        received: job.received,
                    };
                    if tx.send(done).is_err() {
                        return; // the main loop is gone
                    }
                    wake();
                }
            })?;
        Ok(FaceWorker {
            slot,
            results,
            thread: Some(thread),
            made,
        })
    }

    /// Hands `job` over; `true` when it replaced an image the worker had not taken (stale).
    pub fn offer(&self, job: Job) -> bool {
        let (m, cv) = &*self.slot;
        let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
        let stale = s.job.replace(job).is_some();
        cv.notify_one();
        stale
    }

    /// The results so far, without waiting.
    pub fn results(&self) -> impl Iterator<Item = Done> + '_ {
        self.results.try_iter()
    }

    /// Stops the worker after its current image: whether an image was still waiting in the
    /// slot (dropped, a stale one), and every result not taken yet, the current image's too,
    /// so the node's counts add up.
    pub fn finish(mut self) -> (bool, Vec<Done>) {
        let mut done = Vec::new();
        let pending = self.close(|d| done.push(d));
        (pending, done)
    }

    fn close(&mut self, mut keep: impl FnMut(Done)) -> bool {
        let (m, cv) = &*self.slot;
        let pending = {
            let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
            s.closed = true;
            s.job.take().is_some()
        };
        cv.notify_one();
        if !self.made.load(Ordering::Acquire) {
            // Still loading the networks (seconds): left to finish on its own and see the close;
            // it has no result yet.
            self.thread.take();
            return pending;
        }
        // A worker blocked on a full channel needs its results drained to see the close.
        while let Some(t) = self.thread.take() {
            while !t.is_finished() {
                self.results.try_iter().for_each(&mut keep);
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = t.join();
        }
        self.results.try_iter().for_each(keep);
        pending
    }
}

impl Drop for FaceWorker {
    fn drop(&mut self) {
        self.close(drop);
    }
}

/// The next job, waiting for one; `None` once closed.
fn take(slot: &(Mutex<Slot>, Condvar)) -> Option<Job> {
    let (m, cv) = slot;
    let mut s = m.lock().unwrap_or_else(|p| p.into_inner());
    loop {
        if s.closed {
            return None;
        }
        if let Some(j) = s.job.take() {
            return Some(j);
        }
        s = cv.wait(s).unwrap_or_else(|p| p.into_inner());
    }
}

fn recognise(source: &mut dyn FaceSource, job: &Job, topic: &str, max_pixels: u64) -> Outcome {
    let img = match job.image.to_rgb(topic, max_pixels) {
        Ok(i) => i,
        Err(p) => return Outcome::Bad(p),
    };
    let t = Instant::now();
    match source.faces(&img, &job.camera) {
        Ok(faces) => Outcome::Faces {
            stamp: img.stamp,
            faces,
            busy: t.elapsed(),
        },
        Err(e) => Outcome::Failed {
            stamp: img.stamp,
            error: format!("{e:#}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Bytes, Header, Time};
    use idtrack_core::{CameraInfo, RgbImage, SensorMount};

    /// A face source that waits until it is let go, then names one face per image.
    struct Gate(Arc<AtomicBool>);

    impl FaceSource for Gate {
        fn faces(
            &mut self,
            img: &RgbImage,
            _: &CameraGeometry,
        ) -> anyhow::Result<Vec<FaceObservation>> {
            while !self.0.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(2));
            }
            if img.data[0] == 255 {
                anyhow::bail!("no");
            }
            Ok(vec![FaceObservation {
                stamp: img.stamp,
                name: "alice".into(),
                score: 0.9,
                u: 0.0,
                v: 0.0,
                bbox: Default::default(),
            }])
        }
    }

    fn job(sec: i32, first: u8) -> Job {
        Job {
            image: Image {
                header: Header {
                    stamp: Time { sec, nanosec: 0 },
                    frame_id: String::new(),
                },
                height: 1,
                width: 1,
                encoding: "rgb8".into(),
                is_bigendian: 0,
                step: 3,
                data: Bytes(vec![first, 0, 0]),
            },
            camera: CameraGeometry::new(CameraInfo::d435_640x480(), SensorMount::default()),
            received: Instant::now(),
        }
    }

    fn wait(w: &FaceWorker, n: usize) -> Vec<Done> {
        let mut out = Vec::new();
        let t = Instant::now();
        while out.len() < n && t.elapsed() < Duration::from_secs(10) {
            out.extend(w.results());
            std::thread::sleep(Duration::from_millis(2));
        }
        out
    }

    #[test]
    fn the_worker_takes_the_newest_image_and_drops_the_stale_ones() {
        let go = Arc::new(AtomicBool::new(false));
        let g = go.clone();
        let w = FaceWorker::start(
            Box::new(move || Ok(Box::new(Gate(g)) as SendFaceSource)),
            "/c".into(),
            10,
            || {},
        )
        .unwrap();
        // The first image is taken at once and blocks the worker; of the next three only
        // the last is still in the slot when it is free again.
        assert!(!w.offer(job(1, 0)));
        std::thread::sleep(Duration::from_millis(100));
        assert!(!w.offer(job(2, 0)));
        assert!(w.offer(job(3, 0)), "image 2 was stale");
        assert!(w.offer(job(4, 255)), "image 3 was stale");
        go.store(true, Ordering::Relaxed);
        let done = wait(&w, 3);
        let stamps: Vec<String> = done
            .iter()
            .map(|d| match &d.outcome {
                Outcome::Faces { stamp, faces, .. } => {
                    format!("faces {} {}", stamp.secs_f64(), faces.len())
                }
                Outcome::Failed { stamp, error } => format!("failed {} {error}", stamp.secs_f64()),
                Outcome::Ready => "ready".into(),
                _ => "other".into(),
            })
            .collect();
        assert_eq!(stamps, ["ready", "faces 1 1", "failed 4 no"]);
        // A bad image comes back as such.
        let mut bad = job(5, 0);
        bad.image.encoding = "mono8".into();
        w.offer(bad);
        assert!(matches!(
            &wait(&w, 1)[..],
            [Done {
                outcome: Outcome::Bad(ImageProblem::Encoding { .. }),
                ..
            }]
        ));
        let (pending, rest) = w.finish();
        assert!(!pending && rest.is_empty());
    }

    #[test]
    fn a_face_source_that_cannot_be_made_is_reported() {
        let w = FaceWorker::start(
            Box::new(|| anyhow::bail!("no models")),
            "/c".into(),
            10,
            || {},
        )
        .unwrap();
        assert!(
            matches!(&wait(&w, 1)[..], [Done { outcome: Outcome::Unavailable(e), .. }] if e == "no models")
        );
    }

    #[test]
    fn stopping_does_not_wait_for_networks_still_loading() {
        let go = Arc::new(AtomicBool::new(false));
        let g = go.clone();
        let w = FaceWorker::start(
            Box::new(move || {
                while !g.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(2));
                }
                Ok(Box::new(Gate(g)) as SendFaceSource)
            }),
            "/c".into(),
            10,
            || {},
        )
        .unwrap();
        assert!(!w.offer(job(1, 0)));
        // Were finish to wait for the loading, this would never return: `go` is set after it.
        let (pending, rest) = w.finish();
        assert!(pending, "the image never taken is reported");
        assert!(rest.is_empty());
        go.store(true, Ordering::Relaxed);
    }
}
