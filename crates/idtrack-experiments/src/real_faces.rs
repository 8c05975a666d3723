//! The real face networks as a face source (`--faces real`, `calibrate-faces`).

use crate::runner::SimFaceSource;
use anyhow::Context;
use idtrack_core::BoundingBox;
use idtrack_core::{FaceObservation, GroundTruthFrame, RgbImage, Stamp};
use idtrack_face::FaceDetection;
use idtrack_face::{
    EmbedderKind, FaceModels, FacePipeline, FaceRecogniser, FaceRecogniserConfig, Gallery,
    ModelStore, MtcnnConfig, TractBackend,
};
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::{
    FaceNetworks, FaceSchedule, FaceSettings, GuidedSearch, SearchStats, TrackHint,
};
use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

/// A recogniser with `gallery` (a file from `idtrack face enroll`) or, without one, a gallery
/// enrolled now from the built-in enrolment photos (the repository's `knn_examples/train/`,
/// largest face of each photo).
pub fn recogniser(
    gallery: Option<&Path>,
    models_dir: Option<&Path>,
) -> anyhow::Result<FaceRecogniser> {
    let gallery = gallery_for(gallery, models_dir)?;
    FaceRecogniser::new(FaceRecogniserConfig::default(), models_dir, gallery)
}

/// The gallery file, or one enrolled from the built-in photos (see [`recogniser`]).
fn gallery_for(gallery: Option<&Path>, models_dir: Option<&Path>) -> anyhow::Result<Gallery> {
    Ok(match gallery {
        Some(p) => Gallery::load(p)?,
        None => {
            let kind = EmbedderKind::default();
            let models = FaceModels::from_store(&ModelStore::new(models_dir), kind)?;
            let mut pipe = FacePipeline::load(&models, MtcnnConfig::default(), &TractBackend)?;
            let mut g = Gallery::new(kind, idtrack_face::enrol::embedding_dim(kind));
            let photos = idtrack_sim::faces::enrolment_photos()?;
            for name in idtrack_sim::faces::enrolled_names() {
                let mut embs = Vec::new();
                for p in photos.iter().filter(|p| p.name == name) {
                    let (width, height) = p.image.dimensions();
                    let img = RgbImage {
                        stamp: Stamp::ZERO,
                        width,
                        height,
                        data: p.image.as_raw().clone(),
                    };
                    let e = idtrack_face::enrol::largest_face_embedding(&mut pipe, &img)
                        .with_context(|| format!("built-in enrolment photo {name}/{}", p.file))?;
                    embs.extend(e);
                }
                if embs.is_empty() {
                    anyhow::bail!("no face found in the built-in enrolment photos of `{name}`");
                }
                g.add(&name, embs)?;
            }
            g
        }
    })
}

/// Recognisers for simulations that run at once on several threads (`experiments --faces real
/// --jobs N`): the gallery is enrolled once, each simulation takes a recogniser of its own (made
/// on first need, so at most one per thread) and gives it back when it ends.
pub struct RecogniserPool {
    gallery: Gallery,
    models_dir: Option<std::path::PathBuf>,
    free: std::sync::Mutex<Vec<FaceRecogniser>>,
    settings: FaceSettings,
    /// Recognisers made so far (one per simulation running at once).
    pub made: std::sync::atomic::AtomicUsize,
}

impl RecogniserPool {
    pub fn new(
        gallery: Option<&Path>,
        models_dir: Option<&Path>,
        settings: FaceSettings,
    ) -> anyhow::Result<Self> {
        let g = gallery_for(gallery, models_dir)?;
        let first = FaceRecogniser::new(FaceRecogniserConfig::default(), models_dir, g.clone())?;
        Ok(RecogniserPool {
            gallery: g,
            models_dir: models_dir.map(Path::to_path_buf),
            free: std::sync::Mutex::new(vec![first]),
            settings,
            made: 1.into(),
        })
    }

    fn take(&self) -> anyhow::Result<FaceRecogniser> {
        if let Some(r) = self.free.lock().ok().and_then(|mut f| f.pop()) {
            return Ok(r);
        }
        self.made.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        FaceRecogniser::new(
            FaceRecogniserConfig::default(),
            self.models_dir.as_deref(),
            self.gallery.clone(),
        )
    }

    /// A face source for one simulation, holding one recogniser until it is dropped.
    pub fn source(self: &std::sync::Arc<Self>) -> anyhow::Result<PooledFaces> {
        Ok(PooledFaces {
            search: Some(idtrack_pipeline::faces::guided(
                self.take()?,
                &self.settings,
            )),
            schedule: FaceSchedule::new(&self.settings),
            pool: self.clone(),
            failures: 0,
        })
    }
}

/// `--faces real` on one of several threads: [`RealFaces`] with a recogniser of its own.
pub struct PooledFaces {
    search: Option<GuidedSearch<FaceRecogniser>>,
    schedule: FaceSchedule,
    pool: std::sync::Arc<RecogniserPool>,
    pub failures: u64,
}

impl Drop for PooledFaces {
    fn drop(&mut self) {
        if let (Some(s), Ok(mut free)) = (self.search.take(), self.pool.free.lock()) {
            free.push(s.nets);
        }
    }
}

impl SimFaceSource for PooledFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        self.faces_near(img, gt, camera, None)
    }
    fn faces_near(
        &mut self,
        img: &RgbImage,
        _gt: &GroundTruthFrame,
        camera: &CameraGeometry,
        tracks: Option<&[TrackHint]>,
    ) -> Vec<FaceObservation> {
        let Some(s) = self.search.as_mut() else {
            return Vec::new();
        };
        search_counted(s, img, camera, tracks, &mut self.failures)
    }
    fn due(&mut self, stamp: Stamp) -> bool {
        self.schedule.due(stamp)
    }
    fn search_stats(&self) -> SearchStats {
        self.search.as_ref().map(|s| s.stats).unwrap_or_default()
    }
    fn describe(&self) -> String {
        "real networks".into()
    }
}

/// One image through the search; a failure is counted (warned once) and gives no faces.
fn search_counted<N: FaceNetworks>(
    s: &mut GuidedSearch<N>,
    img: &RgbImage,
    camera: &CameraGeometry,
    tracks: Option<&[TrackHint]>,
    failures: &mut u64,
) -> Vec<FaceObservation> {
    match s.faces_near(img, camera, tracks) {
        Ok(f) => f,
        Err(e) => {
            *failures += 1;
            if *failures == 1 {
                eprintln!("warning: face recognition failed (counted, frame skipped): {e:#}");
            }
            Vec::new()
        }
    }
}

/// One recogniser's networks shared by the runs of one thread (loading models takes seconds);
/// each run keeps its own search state (track ids restart with every simulation).
pub struct SharedNets(pub Rc<RefCell<FaceRecogniser>>);

impl FaceNetworks for SharedNets {
    type Detection = FaceDetection;
    fn check(&self, img: &RgbImage, camera: &CameraGeometry) -> anyhow::Result<()> {
        self.0.borrow().check(img, camera)
    }
    fn detect(&mut self, img: &RgbImage) -> anyhow::Result<Vec<FaceDetection>> {
        self.0.borrow_mut().detect(img)
    }
    fn bbox(d: &FaceDetection) -> BoundingBox {
        FaceRecogniser::bbox(d)
    }
    fn mapped(d: &FaceDetection, scale: f64, dx: f64, dy: f64) -> FaceDetection {
        FaceRecogniser::mapped(d, scale, dx, dy)
    }
    fn min_face_px(&self) -> f64 {
        self.0.borrow().min_face_px()
    }
    fn identify(
        &mut self,
        img: &RgbImage,
        faces: &[FaceDetection],
    ) -> anyhow::Result<Vec<(String, f64)>> {
        self.0.borrow_mut().identify(img, faces)
    }
}

/// `--faces real` on one thread. It never reads the ground truth the runner hands it.
pub struct RealFaces {
    search: GuidedSearch<SharedNets>,
    schedule: FaceSchedule,
    pub failures: u64,
}

impl RealFaces {
    pub fn shared(rec: Rc<RefCell<FaceRecogniser>>, settings: &FaceSettings) -> Self {
        RealFaces {
            search: idtrack_pipeline::faces::guided(SharedNets(rec), settings),
            schedule: FaceSchedule::new(settings),
            failures: 0,
        }
    }
}

impl SimFaceSource for RealFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        self.faces_near(img, gt, camera, None)
    }
    fn faces_near(
        &mut self,
        img: &RgbImage,
        _gt: &GroundTruthFrame,
        camera: &CameraGeometry,
        tracks: Option<&[TrackHint]>,
    ) -> Vec<FaceObservation> {
        search_counted(&mut self.search, img, camera, tracks, &mut self.failures)
    }
    fn due(&mut self, stamp: Stamp) -> bool {
        self.schedule.due(stamp)
    }
    fn search_stats(&self) -> SearchStats {
        self.search.stats
    }
    fn describe(&self) -> String {
        "real networks".into()
    }
}
