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
/// enrolled now from the shared face set's `knn_examples/train/` (largest face of each photo).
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
            let dir = idtrack_core::testdata::shared_dir().join("data/faces/knn_examples/train");
            let mut g = Gallery::new(kind, pipe_dim(kind));
            let mut people: Vec<_> = std::fs::read_dir(&dir)
                .with_context(|| format!("{}: cannot enrol the default gallery", dir.display()))?
                .filter_map(|e| e.ok())
                .filter(|e| e.path().is_dir())
                .collect();
            people.sort_by_key(|e| e.file_name());
            for person in people {
                let name = person.file_name().to_string_lossy().to_string();
                let mut embs = Vec::new();
                let mut files: Vec<_> = std::fs::read_dir(person.path())?
                    .filter_map(|e| e.ok())
                    .map(|e| e.path())
                    .filter(|p| {
                        p.extension().and_then(|x| x.to_str()).is_some_and(|x| {
                            ["jpg", "jpeg", "png"].contains(&x.to_ascii_lowercase().as_str())
                        })
                    })
                    .collect();
                files.sort();
                for f in files {
                    let img = idtrack_face::imgproc::load_rgb(&f, Stamp::ZERO)?;
                    if let Some((_, e)) = pipe
                        .analyse(&img)?
                        .into_iter()
                        .max_by(|a, b| a.0.bbox.area().total_cmp(&b.0.bbox.area()))
                    {
                        embs.push(e);
                    }
                }
                if !embs.is_empty() {
                    g.add(&name, embs)?;
                }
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
