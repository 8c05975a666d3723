//! Face recognition for idtrack, on the CPU in pure Rust: the second half of the paper's pipeline.
//!
//! From an RGB image to `[name, score, u, v, box]` for every face ([`FaceObservation`]): MTCNN
//! finds faces and five landmarks ([`mtcnn`]), each face is aligned ([`align`]) and embedded by
//! MobileFaceNet (default) or the paper's FaceNet ([`embed`]), and the embedding is compared with an
//! enrolled [`Gallery`]; below the gallery's threshold the face is `unknown`.
//!
//! Inference runs with tract behind [`backend::InferenceBackend`]. Models come from
//! `idtrack models install` ([`models`]) and are never downloaded at run time.

pub mod align;
pub mod backend;
pub mod bench;
pub mod depthwise;
pub mod draw;
pub mod embed;
pub mod enrol;
pub mod gallery;
pub mod imgproc;
pub mod models;
pub mod mtcnn;
pub mod nearest;
pub mod prelu;
pub mod retinaface;

pub use backend::{InferenceBackend, Network, TractBackend};
pub use embed::{Embedder, EmbedderKind, FaceNet, MobileFaceNet};
pub use gallery::{
    choose_threshold, validate_name, ClassifierKind, Gallery, Match, PersonRecord, ThresholdReport,
};
pub use models::{ModelStore, INSTALL_COMMAND};
pub use mtcnn::{Mtcnn, MtcnnConfig};
pub use retinaface::{RetinaFace, RetinaFaceConfig};

use anyhow::Result;
use idtrack_core::{BoundingBox, CameraInfo, FaceObservation, RgbImage};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A detected face with its L2-normalised embedding.
pub type EmbeddedFace = (FaceDetection, Vec<f32>);

/// One detected face: its box (pixels, top-left + size), detector score and five landmarks
/// (left eye, right eye, nose, left and right mouth corner as seen in the image; `[x, y]` pixels).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaceDetection {
    pub bbox: BoundingBox,
    pub score: f64,
    pub landmarks: [[f64; 2]; 5],
}

/// Anything that finds faces in an image ([`Mtcnn`], [`RetinaFace`]).
pub trait FaceDetector: Send {
    fn detect(&mut self, img: &RgbImage) -> Result<Vec<FaceDetection>>;
    /// The smallest face it finds, pixels.
    fn min_face_px(&self) -> f64;
}

/// Which face detector a pipeline runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// MTCNN, the paper's detector (default).
    #[default]
    Mtcnn,
    /// RetinaFace-MobileNet0.25: one network pass instead of a pyramid plus two refinement nets.
    RetinaFace,
}

impl DetectorKind {
    pub fn name(&self) -> &'static str {
        match self {
            DetectorKind::Mtcnn => "mtcnn",
            DetectorKind::RetinaFace => "retinaface",
        }
    }
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "mtcnn" => Ok(DetectorKind::Mtcnn),
            "retinaface" => Ok(DetectorKind::RetinaFace),
            _ => anyhow::bail!("unknown detector `{s}` (expected mtcnn or retinaface)"),
        }
    }
}

/// The detector to build and the settings of each kind (only the chosen one is used).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct DetectorConfig {
    pub kind: DetectorKind,
    pub mtcnn: MtcnnConfig,
    pub retinaface: RetinaFaceConfig,
}

/// The model files a pipeline loads. Build it from a [`ModelStore`], or set the paths to your own
/// files (same input/output layout). Only the chosen detector's files must exist.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceModels {
    pub pnet: PathBuf,
    pub rnet: PathBuf,
    pub onet: PathBuf,
    pub embedder: EmbedderKind,
    pub embedder_path: PathBuf,
    /// RetinaFace's ONNX file (used only with [`DetectorKind::RetinaFace`]).
    pub retinaface: PathBuf,
}

impl FaceModels {
    /// The installed MTCNN and `embedder` models; fails with the install command when one is
    /// missing.
    pub fn from_store(store: &ModelStore, embedder: EmbedderKind) -> Result<Self> {
        Self::from_store_for(store, embedder, DetectorKind::Mtcnn)
    }

    /// The installed models for `detector` and `embedder`; fails with the install command when
    /// one of them is missing (the other detector's files need not be installed).
    pub fn from_store_for(
        store: &ModelStore,
        embedder: EmbedderKind,
        detector: DetectorKind,
    ) -> Result<Self> {
        let e = match embedder {
            EmbedderKind::MobileFaceNet => &models::MOBILEFACENET,
            EmbedderKind::FaceNet => &models::FACENET,
        };
        let get = |m: &models::ModelFile, needed: bool| {
            if needed {
                store.require(m)
            } else {
                Ok(store.path(m))
            }
        };
        let mtcnn = detector == DetectorKind::Mtcnn;
        Ok(FaceModels {
            pnet: get(&models::PNET, mtcnn)?,
            rnet: get(&models::RNET, mtcnn)?,
            onet: get(&models::ONET, mtcnn)?,
            embedder,
            embedder_path: store.require(e)?,
            retinaface: get(&models::RETINAFACE, !mtcnn)?,
        })
    }
}

/// Time spent per stage in one call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    pub detect: Duration,
    pub align: Duration,
    pub embed: Duration,
}

/// Detector + embedder: an image to faces with embeddings.
pub struct FacePipeline {
    pub detector: Box<dyn FaceDetector>,
    pub embedder: Box<dyn Embedder>,
    img: Vec<f32>,
    inputs: Vec<f32>,
}

impl FacePipeline {
    pub fn new(detector: Box<dyn FaceDetector>, embedder: Box<dyn Embedder>) -> Self {
        FacePipeline {
            detector,
            embedder,
            img: Vec::new(),
            inputs: Vec::new(),
        }
    }

    /// MTCNN + the chosen embedder, loaded once with `backend`.
    pub fn load(
        models: &FaceModels,
        mtcnn: MtcnnConfig,
        backend: &dyn InferenceBackend,
    ) -> Result<Self> {
        let cfg = DetectorConfig {
            mtcnn,
            ..Default::default()
        };
        Self::load_with(models, &cfg, backend)
    }

    /// The configured detector + the chosen embedder, loaded once with `backend`.
    pub fn load_with(
        models: &FaceModels,
        detector: &DetectorConfig,
        backend: &dyn InferenceBackend,
    ) -> Result<Self> {
        let det: Box<dyn FaceDetector> = match detector.kind {
            DetectorKind::Mtcnn => Box::new(Mtcnn::new(
                detector.mtcnn.clone(),
                backend.load(&models.pnet)?,
                backend.load(&models.rnet)?,
                backend.load(&models.onet)?,
            )?),
            DetectorKind::RetinaFace => Box::new(RetinaFace::new(
                detector.retinaface.clone(),
                backend.load(&models.retinaface)?,
            )?),
        };
        let net = backend.load(&models.embedder_path)?;
        let emb: Box<dyn Embedder> = match models.embedder {
            EmbedderKind::MobileFaceNet => Box::new(MobileFaceNet::new(net, 2)),
            EmbedderKind::FaceNet => Box::new(FaceNet::new(net)),
        };
        Ok(Self::new(det, emb))
    }

    /// Every face with its L2-normalised embedding, and the time of each stage.
    pub fn analyse_timed(&mut self, img: &RgbImage) -> Result<(Vec<EmbeddedFace>, StageTimes)> {
        let t0 = Instant::now();
        let faces = self.detector.detect(img)?;
        let t1 = Instant::now();
        let (embs, align, embed) = self.embed_timed(img, &faces)?;
        Ok((
            faces.into_iter().zip(embs).collect(),
            StageTimes {
                detect: t1 - t0,
                align,
                embed,
            },
        ))
    }

    /// The L2-normalised embedding of each of `faces` (found in `img`), in order.
    pub fn embed(&mut self, img: &RgbImage, faces: &[FaceDetection]) -> Result<Vec<Vec<f32>>> {
        Ok(self.embed_timed(img, faces)?.0)
    }

    /// [`Self::embed`] with the time of the alignment and of the network.
    fn embed_timed(
        &mut self,
        img: &RgbImage,
        faces: &[FaceDetection],
    ) -> Result<(Vec<Vec<f32>>, Duration, Duration)> {
        let t0 = Instant::now();
        if faces.is_empty() {
            return Ok((Vec::new(), Duration::ZERO, Duration::ZERO));
        }
        imgproc::to_f32(img, &mut self.img);
        self.inputs.clear();
        let (w, h) = (img.width as usize, img.height as usize);
        for f in faces {
            self.embedder.align(&self.img, w, h, f, &mut self.inputs);
        }
        let t1 = Instant::now();
        let embs = self.embedder.embed_aligned(&self.inputs, faces.len())?;
        Ok((embs, t1 - t0, t1.elapsed()))
    }

    pub fn analyse(&mut self, img: &RgbImage) -> Result<Vec<(FaceDetection, Vec<f32>)>> {
        Ok(self.analyse_timed(img)?.0)
    }
}

/// Settings of the streaming recogniser. Defaults: MTCNN (the paper's detector) with its reference
/// values, the gallery's threshold.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FaceRecogniserConfig {
    pub mtcnn: MtcnnConfig,
    /// Overrides the gallery's `unknown` threshold when set.
    pub threshold: Option<f32>,
    /// Which detector runs (MTCNN by default).
    pub detector: DetectorKind,
    /// RetinaFace's settings (used when `detector` is `retinaface`).
    pub retinaface: RetinaFaceConfig,
}

impl FaceRecogniserConfig {
    pub fn detector_config(&self) -> DetectorConfig {
        DetectorConfig {
            kind: self.detector,
            mtcnn: self.mtcnn.clone(),
            retinaface: self.retinaface.clone(),
        }
    }
}

/// A face with its detection, name and score.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecognisedFace {
    pub detection: FaceDetection,
    /// Gallery name or `unknown`.
    pub name: String,
    pub score: f32,
    /// The closest enrolled name whatever the threshold.
    pub nearest: Option<String>,
}

/// The face recogniser for streams: `RgbImage` (+ `CameraInfo`) in, [`FaceObservation`]s out,
/// stamped with the image's stamp. Holds its models and buffers; runs at its own rate.
pub struct FaceRecogniser {
    pub config: FaceRecogniserConfig,
    pub pipeline: FacePipeline,
    pub gallery: Gallery,
}

impl FaceRecogniser {
    /// Loads the gallery's embedder and MTCNN from `models_dir` (None: `$IDTRACK_MODELS` or the
    /// XDG cache) with tract.
    pub fn new(
        config: FaceRecogniserConfig,
        models_dir: Option<&Path>,
        gallery: Gallery,
    ) -> Result<Self> {
        let models = FaceModels::from_store_for(
            &ModelStore::new(models_dir),
            gallery.embedder,
            config.detector,
        )?;
        Self::with_models(config, &models, gallery, &TractBackend)
    }

    /// With explicit model files and backend.
    pub fn with_models(
        config: FaceRecogniserConfig,
        models: &FaceModels,
        gallery: Gallery,
        backend: &dyn InferenceBackend,
    ) -> Result<Self> {
        if models.embedder != gallery.embedder {
            anyhow::bail!(
                "gallery was enrolled with {} but the models are for {}",
                gallery.embedder.name(),
                models.embedder.name()
            );
        }
        let pipeline = FacePipeline::load_with(models, &config.detector_config(), backend)?;
        gallery.check_dim(pipeline.embedder.dim())?;
        Ok(FaceRecogniser {
            config,
            pipeline,
            gallery,
        })
    }

    /// The gallery's match for an embedding, with the configured threshold.
    pub fn classify(&self, e: &[f32]) -> Match {
        let mut m = self.gallery.classify(e);
        if let Some(t) = self.config.threshold {
            m.name = match (&m.nearest, m.score >= t) {
                (Some(n), true) => n.clone(),
                _ => idtrack_core::UNKNOWN.to_string(),
            };
        }
        m
    }

    /// Every face with detection details (landmarks) and its name.
    pub fn recognise_detailed(&mut self, img: &RgbImage) -> Result<Vec<RecognisedFace>> {
        let faces = self.pipeline.analyse(img)?;
        Ok(faces
            .into_iter()
            .map(|(d, e)| {
                let m = self.classify(&e);
                RecognisedFace {
                    detection: d,
                    name: m.name,
                    score: m.score,
                    nearest: m.nearest,
                }
            })
            .collect())
    }

    /// The paper's face recogniser output for one frame.
    pub fn recognise(
        &mut self,
        img: &RgbImage,
        camera: &CameraInfo,
    ) -> Result<Vec<FaceObservation>> {
        check_image(img, camera)?;
        Ok(self
            .recognise_detailed(img)?
            .into_iter()
            .map(|f| {
                let (u, v) = f.detection.bbox.centre();
                FaceObservation {
                    stamp: img.stamp,
                    name: f.name,
                    score: f.score as f64,
                    u,
                    v,
                    bbox: f.detection.bbox,
                }
            })
            .collect())
    }
}

/// An error unless `camera` is valid and describes images of `img`'s size.
pub fn check_image(img: &RgbImage, camera: &CameraInfo) -> Result<()> {
    camera.validate("camera_info")?;
    if camera.width != img.width || camera.height != img.height {
        anyhow::bail!(
            "rgb image is {}x{} but camera_info (fields width/height) says {}x{}",
            img.width,
            img.height,
            camera.width,
            camera.height
        );
    }
    Ok(())
}
