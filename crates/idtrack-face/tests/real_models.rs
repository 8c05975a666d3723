//! End-to-end tests on the real networks (installed by `idtrack models install`, as scripts/test.sh
//! does) and the shared face photos. Outside CI a missing model or photo skips with a message; with
//! `CI=true` it fails. The models are loaded once per test binary.

use idtrack_core::{CameraInfo, RgbImage, Stamp, UNKNOWN};
use idtrack_face::embed::cosine;
use idtrack_face::imgproc::load_rgb;
use idtrack_face::{
    EmbedderKind, FaceModels, FacePipeline, FaceRecogniser, FaceRecogniserConfig, Gallery,
    ModelStore, MtcnnConfig, TractBackend,
};
use idtrack_testdata::data_file;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};

fn in_ci() -> bool {
    std::env::var("CI").map(|v| v == "true").unwrap_or(false)
}

fn models() -> Option<FaceModels> {
    match FaceModels::from_store(&ModelStore::new(None), EmbedderKind::MobileFaceNet) {
        Ok(m) => Some(m),
        Err(e) if in_ci() => panic!("face models missing in CI: {e:#}"),
        Err(e) => {
            eprintln!("skipping: {e:#}");
            None
        }
    }
}

/// The pipeline, loaded once for the whole test binary (test-only shared state).
fn pipeline() -> Option<MutexGuard<'static, FacePipeline>> {
    static P: OnceLock<Option<Mutex<FacePipeline>>> = OnceLock::new();
    P.get_or_init(|| {
        let m = models()?;
        Some(Mutex::new(
            FacePipeline::load(&m, MtcnnConfig::default(), &TractBackend).expect("load models"),
        ))
    })
    .as_ref()
    .map(|m| m.lock().unwrap_or_else(|e| e.into_inner()))
}

fn faces_dir() -> Option<PathBuf> {
    Some(data_file("faces"))
}

fn images(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

/// Embeddings of the largest face of each training image, by person (computed once).
fn train_embeddings(p: &mut FacePipeline, root: &Path) -> BTreeMap<String, Vec<Vec<f32>>> {
    static T: OnceLock<BTreeMap<String, Vec<Vec<f32>>>> = OnceLock::new();
    T.get_or_init(|| compute_train_embeddings(p, root)).clone()
}

fn compute_train_embeddings(p: &mut FacePipeline, root: &Path) -> BTreeMap<String, Vec<Vec<f32>>> {
    let mut out = BTreeMap::new();
    let train = root.join("knn_examples/train");
    let mut people: Vec<PathBuf> = std::fs::read_dir(&train)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    people.sort();
    for d in people {
        let name = d.file_name().unwrap().to_string_lossy().to_string();
        for img in images(&d) {
            let faces = p.analyse(&load_rgb(&img, Stamp::ZERO).unwrap()).unwrap();
            let (_, e) = faces
                .into_iter()
                .max_by(|a, b| a.0.bbox.area().total_cmp(&b.0.bbox.area()))
                .unwrap_or_else(|| panic!("no face in training image {}", img.display()));
            out.entry(name.clone()).or_insert_with(Vec::new).push(e);
        }
    }
    out
}

fn gallery_of(train: &BTreeMap<String, Vec<Vec<f32>>>, only: Option<&[&str]>) -> Gallery {
    let mut g = Gallery::new(EmbedderKind::MobileFaceNet, 192);
    for (n, v) in train {
        if only.is_none_or(|o| o.contains(&n.as_str())) {
            g.add(n, v.clone()).unwrap();
        }
    }
    g
}

/// Names of the faces in an image, sorted.
fn names(p: &mut FacePipeline, g: &Gallery, img: &Path) -> Vec<(String, f32)> {
    let faces = p.analyse(&load_rgb(img, Stamp::ZERO).unwrap()).unwrap();
    let mut v: Vec<(String, f32)> = faces
        .iter()
        .map(|(_, e)| {
            let m = g.classify(e);
            (m.name, m.score)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

/// Who is in each test photo (from the data set's file names and a look at the pictures).
const EXPECTED: &[(&str, &[&str])] = &[
    ("knn_examples/test/alex_lacamoire1.jpg", &["alex_lacamoire"]),
    ("knn_examples/test/johnsnow_test1.jpg", &["kit_harington"]),
    (
        "knn_examples/test/kit_with_rose.jpg",
        &["kit_harington", "rose_leslie"],
    ),
    ("knn_examples/test/obama1.jpg", &["obama"]),
    // Also a girl in the lower right, who is not enrolled.
    (
        "knn_examples/test/obama_and_biden.jpg",
        &["biden", "obama", "unknown"],
    ),
    ("extra/obama-240p.jpg", &["obama"]),
    ("extra/obama-480p.jpg", &["obama"]),
    ("extra/obama3.jpg", &["obama"]),
    ("extra/obama_partial_face.jpg", &["obama"]),
    ("extra/two_people.jpg", &["biden", "obama"]),
    ("extra/32bit.png", &["obama"]),
];

#[test]
fn every_test_face_is_named_correctly() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let train = train_embeddings(&mut p, &root);
    let g = gallery_of(&train, None);
    let mut failures = Vec::new();
    for (rel, want) in EXPECTED {
        let got = names(&mut p, &g, &root.join(rel));
        let got_names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        eprintln!("{rel}: {got:?}");
        if got_names != *want {
            failures.push(format!("{rel}: want {want:?}, got {got:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn people_not_enrolled_are_unknown() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let train = train_embeddings(&mut p, &root);
    // Enrol only the Game of Thrones actors and Alex; Obama and Biden are strangers.
    let g = gallery_of(
        &train,
        Some(&["kit_harington", "rose_leslie", "alex_lacamoire"]),
    );
    for (rel, want) in [
        ("knn_examples/test/obama1.jpg", vec![UNKNOWN]),
        (
            "knn_examples/test/obama_and_biden.jpg",
            vec![UNKNOWN, UNKNOWN, UNKNOWN],
        ),
        ("extra/obama3.jpg", vec![UNKNOWN]),
        (
            "knn_examples/test/kit_with_rose.jpg",
            vec!["kit_harington", "rose_leslie"],
        ),
    ] {
        let got = names(&mut p, &g, &root.join(rel));
        let got_names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(got_names, want, "{rel}: {got:?}");
    }
}

#[test]
fn same_person_embeddings_are_closer_than_different_people() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let train = train_embeddings(&mut p, &root);
    let all: Vec<(&String, &Vec<f32>)> = train
        .iter()
        .flat_map(|(n, v)| v.iter().map(move |e| (n, e)))
        .collect();
    let (mut same, mut diff) = (Vec::new(), Vec::new());
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            let s = cosine(all[i].1, all[j].1);
            if all[i].0 == all[j].0 {
                same.push(s);
            } else {
                diff.push(s);
            }
        }
    }
    let min_same = same.iter().copied().fold(f32::INFINITY, f32::min);
    let max_diff = diff.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    eprintln!("same-person cosine >= {min_same:.3}, different people <= {max_diff:.3}");
    assert!(same.len() >= 4 && diff.len() > 10);
    assert!(min_same > max_diff, "same {same:?} diff max {max_diff}");
    // The default threshold sits between them.
    let t = idtrack_face::gallery::default_threshold(EmbedderKind::MobileFaceNet);
    assert!(
        min_same > t && max_diff < t,
        "threshold {t}: same >= {min_same}, diff <= {max_diff}"
    );
    // Embeddings are unit length.
    for (_, e) in &all {
        let n: f32 = e.iter().map(|v| v * v).sum::<f32>().sqrt();
        assert!((n - 1.0).abs() < 1e-4);
    }
}

#[test]
fn odd_images_are_handled() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let obama = load_rgb(&root.join("knn_examples/test/obama1.jpg"), Stamp::ZERO).unwrap();
    let reference = p.analyse(&obama).unwrap();
    assert_eq!(reference.len(), 1);
    // Grey: an 8-bit luma JPEG/PNG loads as three equal channels and still gives the face.
    let grey_path =
        std::env::temp_dir().join(format!("idtrack-face-grey-{}.png", std::process::id()));
    let dyn_img = image::open(root.join("knn_examples/test/obama1.jpg")).unwrap();
    dyn_img.to_luma8().save(&grey_path).unwrap();
    let grey = load_rgb(&grey_path, Stamp::ZERO).unwrap();
    std::fs::remove_file(&grey_path).ok();
    let g = grey.get(grey.width / 2, grey.height / 2);
    assert!(g[0] == g[1] && g[1] == g[2]);
    let faces = p.analyse(&grey).unwrap();
    assert_eq!(faces.len(), 1);
    assert!(cosine(&faces[0].1, &reference[0].1) > 0.6);
    // 4-channel PNG.
    let rgba = load_rgb(&root.join("extra/32bit.png"), Stamp::ZERO).unwrap();
    assert_eq!(
        rgba.data.len(),
        rgba.width as usize * rgba.height as usize * 3
    );
    assert!(!p.analyse(&rgba).unwrap().is_empty());
    // Tiny: smaller than the smallest face; no face, no error.
    for (w, h) in [(1, 1), (5, 3), (11, 40), (24, 24)] {
        let img = RgbImage::new(Stamp::ZERO, w, h);
        assert!(p.analyse(&img).unwrap().is_empty(), "{w}x{h}");
    }
    // A buffer that does not match its size is an error, not a panic.
    let mut bad = RgbImage::new(Stamp::ZERO, 10, 10);
    bad.data.pop();
    assert!(p.analyse(&bad).is_err());
    // Huge: 4x upscaled photo; detected on a shrunk copy, box mapped back to full resolution.
    let big = image::imageops::resize(
        &image::RgbImage::from_raw(obama.width, obama.height, obama.data.clone()).unwrap(),
        obama.width * 4,
        obama.height * 4,
        image::imageops::FilterType::Triangle,
    );
    let big = RgbImage {
        stamp: Stamp::ZERO,
        width: big.width(),
        height: big.height(),
        data: big.into_raw(),
    };
    let faces = p.analyse(&big).unwrap();
    assert_eq!(faces.len(), 1);
    let (a, b) = (reference[0].0.bbox, faces[0].0.bbox);
    assert!(
        (b.x / 4.0 - a.x).abs() < 0.1 * a.w && (b.w / 4.0 - a.w).abs() < 0.15 * a.w,
        "{a:?} vs {b:?}"
    );
    assert!(cosine(&faces[0].1, &reference[0].1) > 0.7);
}

#[test]
fn streaming_recogniser_gives_stamped_observations() {
    let (Some(root), Some(m)) = (faces_dir(), models()) else {
        return;
    };
    let mut p = pipeline().unwrap();
    let train = train_embeddings(&mut p, &root);
    drop(p);
    let g = gallery_of(&train, None);
    let mut rec =
        FaceRecogniser::with_models(FaceRecogniserConfig::default(), &m, g, &TractBackend).unwrap();
    let mut img = load_rgb(
        &root.join("knn_examples/test/obama_and_biden.jpg"),
        Stamp::ZERO,
    )
    .unwrap();
    img.stamp = Stamp::from_secs_f64(12.5);
    let cam = CameraInfo::from_hfov(img.width, img.height, 60f64.to_radians());
    let obs = rec.recognise(&img, &cam).unwrap();
    assert_eq!(obs.len(), 3);
    for o in &obs {
        assert_eq!(o.stamp, img.stamp);
        let (u, v) = o.bbox.centre();
        assert_eq!((o.u, o.v), (u, v));
        assert!(o.u > 0.0 && o.u < img.width as f64 && o.v > 0.0 && o.v < img.height as f64);
        assert_eq!(o.is_known(), o.score >= 0.45, "{o:?}");
    }
    let mut names: Vec<&str> = obs.iter().map(|o| o.name.as_str()).collect();
    names.sort();
    assert_eq!(names, ["biden", "obama", UNKNOWN]);
    // A camera that does not match the image is refused with the field named.
    let e = rec
        .recognise(&img, &CameraInfo::d435_640x480())
        .unwrap_err()
        .to_string();
    assert!(e.contains("width/height"), "{e}");
    // A threshold override turns everyone unknown.
    rec.config.threshold = Some(1.01);
    assert!(rec
        .recognise(&img, &cam)
        .unwrap()
        .iter()
        .all(|o| !o.is_known()));
}

#[test]
fn installed_models_match_their_pins() {
    if models().is_none() {
        return;
    }
    let store = ModelStore::new(None);
    for m in idtrack_face::models::ALL_MODELS {
        assert_eq!(
            store.state(&m).unwrap(),
            idtrack_face::models::ModelState::Verified,
            "{}",
            m.file
        );
    }
}

/// The paper's FaceNet (run from the frozen TF graph): same person closer than different people,
/// and the default FaceNet threshold between them. Detection is shared with the MobileFaceNet
/// pipeline; only the embedder differs.
#[test]
fn facenet_separates_people_too() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let store = ModelStore::new(None);
    let path = match store.require(&idtrack_face::models::FACENET) {
        Ok(p) => p,
        Err(e) if in_ci() => panic!("{e:#}"),
        Err(e) => return eprintln!("skipping: {e:#}"),
    };
    use idtrack_face::backend::InferenceBackend;
    use idtrack_face::Embedder;
    let mut facenet = idtrack_face::FaceNet::new(TractBackend.load(&path).unwrap());
    let mut all = Vec::new();
    for (person, file) in [
        ("obama", "knn_examples/train/obama/obama.jpg"),
        ("obama", "knn_examples/test/obama1.jpg"),
        ("biden", "knn_examples/train/biden/biden.jpg"),
        ("biden", "extra/two_people.jpg"),
        (
            "kit_harington",
            "knn_examples/train/kit_harington/john1.jpeg",
        ),
        ("kit_harington", "knn_examples/test/johnsnow_test1.jpg"),
    ] {
        let img = load_rgb(&root.join(file), Stamp::ZERO).unwrap();
        let mut faces = p.detector.detect(&img).unwrap();
        if file.ends_with("two_people.jpg") {
            // Biden is the one on the right of that photo.
            faces.sort_by(|a, b| b.bbox.x.total_cmp(&a.bbox.x));
        } else {
            faces.sort_by(|a, b| b.bbox.area().total_cmp(&a.bbox.area()));
        }
        let mut f32img = Vec::new();
        idtrack_face::imgproc::to_f32(&img, &mut f32img);
        let mut input = Vec::new();
        facenet.align(
            &f32img,
            img.width as usize,
            img.height as usize,
            &faces[0],
            &mut input,
        );
        let e = facenet.embed_aligned(&input, 1).unwrap().remove(0);
        assert_eq!(e.len(), 512);
        all.push((person, e));
    }
    let (mut min_same, mut max_diff) = (f32::INFINITY, f32::NEG_INFINITY);
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            let s = cosine(&all[i].1, &all[j].1);
            if all[i].0 == all[j].0 {
                min_same = min_same.min(s);
            } else {
                max_diff = max_diff.max(s);
            }
        }
    }
    eprintln!("facenet: same-person cosine >= {min_same:.3}, different people <= {max_diff:.3}");
    let t = idtrack_face::gallery::default_threshold(EmbedderKind::FaceNet);
    assert!(
        min_same > t && t > max_diff,
        "same >= {min_same}, diff <= {max_diff}, threshold {t}"
    );
}

/// RetinaFace loaded once for the test binary.
fn retinaface() -> Option<MutexGuard<'static, idtrack_face::RetinaFace>> {
    static R: OnceLock<Option<Mutex<idtrack_face::RetinaFace>>> = OnceLock::new();
    R.get_or_init(|| {
        use idtrack_face::backend::InferenceBackend;
        let path = match ModelStore::new(None).require(&idtrack_face::models::RETINAFACE) {
            Ok(p) => p,
            Err(e) if in_ci() => panic!("{e:#}"),
            Err(e) => {
                eprintln!("skipping: {e:#}");
                return None;
            }
        };
        Some(Mutex::new(
            idtrack_face::RetinaFace::new(
                idtrack_face::RetinaFaceConfig::default(),
                TractBackend.load(&path).unwrap(),
            )
            .unwrap(),
        ))
    })
    .as_ref()
    .map(|m| m.lock().unwrap_or_else(|e| e.into_inner()))
}

/// RetinaFace in place of MTCNN: every test face is found and named by the gallery enrolled with
/// MTCNN, its boxes and landmarks agree with MTCNN's (same landmark order), and odd sizes work.
#[test]
fn retinaface_finds_and_names_the_same_faces() {
    let (Some(root), Some(mut p), Some(mut rf)) = (faces_dir(), pipeline(), retinaface()) else {
        return;
    };
    use idtrack_face::FaceDetector;
    let train = train_embeddings(&mut p, &root);
    let g = gallery_of(&train, None);
    let mut failures = Vec::new();
    for (rel, want) in EXPECTED {
        let img = load_rgb(&root.join(rel), Stamp::ZERO).unwrap();
        let found = rf.detect(&img).unwrap();
        let reference = p.detector.detect(&img).unwrap();
        let inputs = align_all(&p, &img, &found);
        let embs = if found.is_empty() {
            Vec::new()
        } else {
            p.embedder.embed_aligned(&inputs, found.len()).unwrap()
        };
        let mut got: Vec<String> = embs.iter().map(|e| g.classify(e).name).collect();
        got.sort();
        eprintln!("{rel}: {got:?}");
        if got != *want {
            failures.push(format!("{rel}: want {want:?}, got {got:?}"));
        }
        // Each RetinaFace face overlaps an MTCNN face, with landmarks in the same order (the
        // image-left eye first) within a fraction of the face size.
        for f in &found {
            let b = f.bbox;
            let m = reference.iter().find(|r| {
                let (cx, cy) = r.bbox.centre();
                (b.x..b.x + b.w).contains(&cx) && (b.y..b.y + b.h).contains(&cy)
            });
            let Some(m) = m else { continue };
            assert!(f.landmarks[0][0] < f.landmarks[1][0], "{rel}: {f:?}");
            for (a, r) in f.landmarks.iter().zip(&m.landmarks) {
                let d = ((a[0] - r[0]).powi(2) + (a[1] - r[1]).powi(2)).sqrt();
                assert!(d < 0.15 * m.bbox.w.max(m.bbox.h), "{rel}: {a:?} vs {r:?}");
            }
            assert!(f.score > 0.9 && f.score <= 1.0);
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    // Tiny images: nothing, no error; a wrong buffer: an error.
    for (w, h) in [(1, 1), (15, 40), (40, 15), (33, 33)] {
        assert!(rf
            .detect(&RgbImage::new(Stamp::ZERO, w, h))
            .unwrap()
            .is_empty());
    }
    let mut bad = RgbImage::new(Stamp::ZERO, 10, 10);
    bad.data.pop();
    assert!(rf.detect(&bad).is_err());
}

/// The embedder input of `faces` in `img`, end to end.
fn align_all(p: &FacePipeline, img: &RgbImage, faces: &[idtrack_face::FaceDetection]) -> Vec<f32> {
    let mut f32img = Vec::new();
    idtrack_face::imgproc::to_f32(img, &mut f32img);
    let mut inputs = Vec::new();
    for f in faces {
        p.embedder.align(
            &f32img,
            img.width as usize,
            img.height as usize,
            f,
            &mut inputs,
        );
    }
    inputs
}

/// The embedder input of every face the pipeline's detector finds in `img`: (faces, inputs).
fn aligned_faces(p: &mut FacePipeline, img: &RgbImage) -> (usize, Vec<f32>) {
    let faces = p.detector.detect(img).unwrap();
    (faces.len(), align_all(p, img, &faces))
}

/// The rebatched MobileFaceNet (the file fixes batch 2): a face embedded alone, in a pair and in
/// a batch of three gets the same embedding.
#[test]
fn mobilefacenet_batches_agree() {
    let (Some(root), Some(mut p)) = (faces_dir(), pipeline()) else {
        return;
    };
    let img = load_rgb(
        &root.join("knn_examples/test/obama_and_biden.jpg"),
        Stamp::ZERO,
    )
    .unwrap();
    let (n, inputs) = aligned_faces(&mut p, &img);
    assert_eq!(n, 3);
    let per = inputs.len() / 3;
    let all = p.embedder.embed_aligned(&inputs, 3).unwrap();
    let pair = p.embedder.embed_aligned(&inputs[per..], 2).unwrap();
    let one = p.embedder.embed_aligned(&inputs[2 * per..], 1).unwrap();
    for (a, b) in [(&all[1], &pair[0]), (&all[2], &pair[1]), (&all[2], &one[0])] {
        assert!(cosine(a, b) > 0.9999, "{}", cosine(a, b));
    }
    // Different faces stay different.
    assert!(cosine(&all[0], &all[1]) < 0.5);
}

/// Our graph rewrites (one-pass PReLU, vectorised channels-last depthwise convolution, see
/// `prelu.rs` and `depthwise.rs`) compute what stock tract computes on the real MobileFaceNet:
/// the same three faces at the file's own batch of 2, through both.
#[test]
fn rewritten_mobilefacenet_matches_stock_tract() {
    use idtrack_face::backend::{NetOutput, Network, TractNet};
    use tract_onnx::prelude::*;
    let (Some(root), Some(m), Some(mut p)) = (faces_dir(), models(), pipeline()) else {
        return;
    };
    let img = load_rgb(
        &root.join("knn_examples/test/obama_and_biden.jpg"),
        Stamp::ZERO,
    )
    .unwrap();
    let (n, mut inputs) = aligned_faces(&mut p, &img);
    assert!(n >= 2);
    inputs.truncate(inputs.len() / n * 2);
    let shape = [2, 112, 112, 3];
    let stock = tract_tflite::tflite()
        .model_for_path(&m.embedder_path)
        .unwrap()
        .into_optimized()
        .unwrap()
        .into_runnable()
        .unwrap()
        .run(tvec!(Tensor::from_shape(&shape, &inputs)
            .unwrap()
            .into_tvalue()))
        .unwrap();
    let stock: Vec<f32> = stock[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect();
    let mut ours = vec![NetOutput::default()];
    let mut net = TractNet::load(&m.embedder_path).unwrap();
    net.run(&inputs, &shape, &mut ours).unwrap();
    assert_eq!(ours[0].data.len(), stock.len());
    for (a, b) in ours[0].data.chunks(192).zip(stock.chunks(192)) {
        let (mut a, mut b) = (a.to_vec(), b.to_vec());
        idtrack_face::embed::l2_normalise(&mut a);
        idtrack_face::embed::l2_normalise(&mut b);
        assert!(cosine(&a, &b) > 0.99999, "{}", cosine(&a, &b));
    }
}
