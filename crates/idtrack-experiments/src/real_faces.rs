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
    let gallery = match gallery {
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
    };
    FaceRecogniser::new(FaceRecogniserConfig::default(), models_dir, gallery)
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
        match self.rec.borrow_mut().faces(img, camera) {
            Ok(f) => f,
            Err(e) => {
                self.failures += 1;
                if self.failures == 1 {
                    eprintln!("warning: face recognition failed (counted, frame skipped): {e:#}");
                }
                Vec::new()
            }
        }
    }
    fn describe(&self) -> String {
        "real networks".into()
    }
}
