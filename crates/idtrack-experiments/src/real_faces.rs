//! The real face networks as a face source (`--faces real`, `calibrate-faces`).

use crate::calibrate::RecogniseFaces;
use crate::runner::FaceSource;
use anyhow::Context;
use idtrack_core::{CameraInfo, FaceObservation, GroundTruthFrame, RgbImage, Stamp};
use idtrack_face::{
    EmbedderKind, FaceModels, FacePipeline, FaceRecogniser, FaceRecogniserConfig, Gallery,
    ModelStore, MtcnnConfig, TractBackend,
};
use idtrack_fusion::CameraGeometry;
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
            let mut g = Gallery::new(kind, pipe_dim(kind));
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
                    let faces = pipe
                        .analyse(&img)
                        .with_context(|| format!("built-in enrolment photo {name}/{}", p.file))?;
                    if let Some((_, e)) = faces
                        .into_iter()
                        .max_by(|a, b| a.0.bbox.area().total_cmp(&b.0.bbox.area()))
                    {
                        embs.push(e);
                    }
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

fn pipe_dim(kind: EmbedderKind) -> usize {
    match kind {
        EmbedderKind::MobileFaceNet => idtrack_face::MobileFaceNet::DIM,
        EmbedderKind::FaceNet => idtrack_face::FaceNet::DIM,
    }
}

impl RecogniseFaces for FaceRecogniser {
    fn recognise(
        &mut self,
        img: &RgbImage,
        camera: &CameraInfo,
    ) -> anyhow::Result<Vec<FaceObservation>> {
        FaceRecogniser::recognise(self, img, camera)
    }
}

/// `--faces real`: one recogniser shared by the runs (loading models takes seconds).
pub struct RealFaces {
    rec: Rc<RefCell<FaceRecogniser>>,
    pub failures: u64,
}

impl RealFaces {
    pub fn shared(rec: Rc<RefCell<FaceRecogniser>>) -> Self {
        RealFaces { rec, failures: 0 }
    }
}

impl FaceSource for RealFaces {
    fn faces(
        &mut self,
        img: &RgbImage,
        _gt: &GroundTruthFrame,
        camera: &CameraGeometry,
    ) -> Vec<FaceObservation> {
        match self.rec.borrow_mut().recognise(img, &camera.info) {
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
