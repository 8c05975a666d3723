//! The real face networks as a face source (`--faces real`, `calibrate-faces`).

use crate::runner::SimFaceSource;
use anyhow::Context;
use idtrack_core::{FaceObservation, GroundTruthFrame, RgbImage, Stamp};
use idtrack_face::{
    EmbedderKind, FaceModels, FacePipeline, FaceRecogniser, FaceRecogniserConfig, Gallery,
    ModelStore, MtcnnConfig, TractBackend,
};
use idtrack_fusion::CameraGeometry;
use idtrack_pipeline::FaceSource;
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
}

impl RecogniserPool {
    pub fn new(gallery: Option<&Path>, models_dir: Option<&Path>) -> anyhow::Result<Self> {
        let g = gallery_for(gallery, models_dir)?;
        let first = FaceRecogniser::new(FaceRecogniserConfig::default(), models_dir, g.clone())?;
        Ok(RecogniserPool {
            gallery: g,
            models_dir: models_dir.map(Path::to_path_buf),
            free: std::sync::Mutex::new(vec![first]),
        })
    }

    fn take(&self) -> anyhow::Result<FaceRecogniser> {
        if let Some(r) = self.free.lock().ok().and_then(|mut f| f.pop()) {
            return Ok(r);
        }
        FaceRecogniser::new(
            FaceRecogniserConfig::default(),
            self.models_dir.as_deref(),
            self.gallery.clone(),
        )
    }

    /// A face source for one simulation, holding one recogniser until it is dropped.
    pub fn source(self: &std::sync::Arc<Self>) -> anyhow::Result<PooledFaces> {
        Ok(PooledFaces {
            rec: Some(self.take()?),
            pool: self.clone(),
            failures: 0,
        })
    }
}

/// `--faces real` on one of several threads: [`RealFaces`] with a recogniser of its own.
pub struct PooledFaces {
    rec: Option<FaceRecogniser>,
    pool: std::sync::Arc<RecogniserPool>,
    pub failures: u64,
}

impl Drop for PooledFaces {
    fn drop(&mut self) {
        if let (Some(r), Ok(mut free)) = (self.rec.take(), self.pool.free.lock()) {
            free.push(r);
        }
    }
}

impl SimFaceSource for PooledFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        _gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        let Some(rec) = self.rec.as_mut() else {
            return Vec::new();
        };
        recognise_counted(rec, img, camera, &mut self.failures)
    }
    fn describe(&self) -> String {
        "real networks".into()
    }
}

/// One image through the networks; a failure is counted (warned once) and gives no faces.
fn recognise_counted(
    rec: &mut FaceRecogniser,
    img: &RgbImage,
    camera: &CameraGeometry,
    failures: &mut u64,
) -> Vec<FaceObservation> {
    match rec.faces(img, camera) {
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

/// `--faces real`: one recogniser shared by the runs (loading models takes seconds). It never
/// reads the ground truth the runner hands it.
pub struct RealFaces {
    rec: Rc<RefCell<FaceRecogniser>>,
    pub failures: u64,
}

impl RealFaces {
    pub fn shared(rec: Rc<RefCell<FaceRecogniser>>) -> Self {
        RealFaces { rec, failures: 0 }
    }
}

impl SimFaceSource for RealFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        _gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        recognise_counted(&mut self.rec.borrow_mut(), img, camera, &mut self.failures)
    }
    fn describe(&self) -> String {
        "real networks".into()
    }
}
