//! The paper's classifier option, measured: a linear SVM over embeddings (one-vs-rest, as the
//! FaceNet reference `classifier.py` trains sklearn's linear `SVC`) against the gallery's
//! nearest-neighbour and nearest-centroid rules, on the same split of the shared photos.
//!
//! `cargo run --release -p idtrack-face --example svm_vs_centroid`
//!
//! Closed set: enrol `knn_examples/train`, name the single-face test photos. Open set: leave each
//! person out of training in turn; their photos must score below the enrolled people's photos
//! (ROC AUC of the best score, genuine = an enrolled person named correctly, impostor = the
//! left-out person), which is what the `unknown` threshold needs.

use anyhow::Result;
use idtrack_core::Stamp;
use idtrack_face::imgproc::load_rgb;
use idtrack_face::{
    ClassifierKind, EmbedderKind, FaceModels, FacePipeline, Gallery, ModelStore, MtcnnConfig,
    TractBackend,
};
use std::collections::BTreeMap;
use std::path::Path;

/// One-vs-rest linear SVMs trained with Pegasos (hinge loss, L2 regularisation, bias as an extra
/// constant feature).
struct LinearSvm {
    names: Vec<String>,
    w: Vec<Vec<f32>>,
}

impl LinearSvm {
    fn train(data: &BTreeMap<String, Vec<Vec<f32>>>, lambda: f32, epochs: usize) -> Self {
        let samples: Vec<(usize, &Vec<f32>)> = data
            .values()
            .enumerate()
            .flat_map(|(k, v)| v.iter().map(move |e| (k, e)))
            .collect();
        let dim = samples[0].1.len() + 1;
        let mut w = vec![vec![0f32; dim]; data.len()];
        let mut t = 0f32;
        // A fixed, deterministic visiting order (a simple LCG shuffle per epoch).
        let mut seed = 12345u64;
        for _ in 0..epochs {
            let mut order: Vec<usize> = (0..samples.len()).collect();
            for i in (1..order.len()).rev() {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                order.swap(i, (seed >> 33) as usize % (i + 1));
            }
            for &i in &order {
                t += 1.0;
                let eta = 1.0 / (lambda * t);
                let (label, x) = samples[i];
                for (k, wk) in w.iter_mut().enumerate() {
                    let y = if k == label { 1.0 } else { -1.0 };
                    let m: f32 =
                        wk[..dim - 1].iter().zip(x).map(|(a, b)| a * b).sum::<f32>() + wk[dim - 1];
                    for v in wk.iter_mut() {
                        *v *= 1.0 - eta * lambda;
                    }
                    if y * m < 1.0 {
                        for (v, xi) in wk.iter_mut().zip(x.iter().chain([&1.0])) {
                            *v += eta * y * xi;
                        }
                    }
                }
            }
        }
        LinearSvm {
            names: data.keys().cloned().collect(),
            w,
        }
    }

    /// Best person and its decision value.
    fn classify(&self, e: &[f32]) -> (String, f32) {
        let d = e.len();
        self.w
            .iter()
            .zip(&self.names)
            .map(|(w, n)| {
                let s = w[..d].iter().zip(e).map(|(a, b)| a * b).sum::<f32>() + w[d];
                (n.clone(), s)
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("people")
    }
}

/// Area under the ROC of genuine vs impostor scores (ties count half).
fn auc(genuine: &[f32], impostor: &[f32]) -> f64 {
    let mut s = 0.0;
    for g in genuine {
        for i in impostor {
            s += if g > i {
                1.0
            } else if g == i {
                0.5
            } else {
                0.0
            };
        }
    }
    s / (genuine.len() * impostor.len()) as f64
}

fn largest(p: &mut FacePipeline, path: &Path) -> Result<Vec<f32>> {
    let faces = p.analyse(&load_rgb(path, Stamp::ZERO)?)?;
    faces
        .into_iter()
        .max_by(|a, b| a.0.bbox.area().total_cmp(&b.0.bbox.area()))
        .map(|(_, e)| e)
        .ok_or_else(|| anyhow::anyhow!("{}: no face", path.display()))
}

fn main() -> Result<()> {
    let root = idtrack_testdata::data_dir().join("faces");
    let models = FaceModels::from_store(&ModelStore::new(None), EmbedderKind::MobileFaceNet)?;
    let mut p = FacePipeline::load(&models, MtcnnConfig::default(), &TractBackend)?;
    let mut train: BTreeMap<String, Vec<Vec<f32>>> = BTreeMap::new();
    let mut people: Vec<_> = std::fs::read_dir(root.join("knn_examples/train"))?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    people.sort();
    for d in people {
        let name = d.file_name().unwrap().to_string_lossy().to_string();
        let mut imgs: Vec<_> = std::fs::read_dir(&d)?
            .map(|e| e.map(|e| e.path()))
            .collect::<Result<_, _>>()?;
        imgs.sort();
        for i in imgs {
            train
                .entry(name.clone())
                .or_default()
                .push(largest(&mut p, &i)?);
        }
    }
    let test: Vec<(&str, Vec<f32>)> = [
        ("alex_lacamoire", "knn_examples/test/alex_lacamoire1.jpg"),
        ("kit_harington", "knn_examples/test/johnsnow_test1.jpg"),
        ("obama", "knn_examples/test/obama1.jpg"),
        ("obama", "extra/obama-240p.jpg"),
        ("obama", "extra/obama-480p.jpg"),
        ("obama", "extra/obama3.jpg"),
        ("obama", "extra/obama_partial_face.jpg"),
        ("obama", "extra/32bit.png"),
    ]
    .into_iter()
    .map(|(n, f)| Ok((n, largest(&mut p, &root.join(f))?)))
    .collect::<Result<_>>()?;

    type Classify<'a> = Box<dyn Fn(&[f32]) -> (String, f32) + 'a>;
    let make = |data: &BTreeMap<String, Vec<Vec<f32>>>, which: &str| -> Classify<'static> {
        match which {
            "svm" => {
                let svm = LinearSvm::train(data, 0.01, 200);
                Box::new(move |e| svm.classify(e))
            }
            _ => {
                let mut g = Gallery::new(EmbedderKind::MobileFaceNet, 192);
                g.classifier = if which == "centroid" {
                    ClassifierKind::Centroid
                } else {
                    ClassifierKind::NearestNeighbour
                };
                for (n, v) in data {
                    g.add(n, v.clone()).unwrap();
                }
                Box::new(move |e| {
                    let m = g.classify(e);
                    (m.nearest.unwrap_or_default(), m.score)
                })
            }
        }
    };
    println!(
        "{:<18} {:>16} {:>18} {:>22} {:>8}",
        "classifier", "closed-set acc.", "open-set ROC AUC", "min genuine - max imp.", "d'"
    );
    for which in ["nearest-neighbour", "centroid", "svm"] {
        let c = make(&train, which);
        let correct = test.iter().filter(|(n, e)| c(e).0 == *n).count();
        // Leave one person out.
        let (mut gen, mut imp) = (Vec::new(), Vec::new());
        for out in train.keys() {
            let rest: BTreeMap<_, _> = train
                .iter()
                .filter(|(n, _)| *n != out)
                .map(|(n, v)| (n.clone(), v.clone()))
                .collect();
            let c = make(&rest, which);
            for (n, e) in &test {
                let (name, s) = c(e);
                if n == out {
                    imp.push(s);
                } else if name == *n {
                    gen.push(s);
                }
            }
        }
        let margin = gen.iter().copied().fold(f32::INFINITY, f32::min)
            - imp.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        // Unit-free separation: d' = (mean_g - mean_i) / sqrt((var_g + var_i) / 2).
        let mv = |v: &[f32]| {
            let m = v.iter().sum::<f32>() / v.len() as f32;
            (
                m,
                v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / v.len() as f32,
            )
        };
        let ((mg, vg), (mi, vi)) = (mv(&gen), mv(&imp));
        let dprime = (mg - mi) / ((vg + vi) / 2.0).sqrt();
        println!(
            "{:<18} {:>10}/{:<5} {:>18.3} {:>22.3} {:>8.2}   ({} genuine, {} impostor)",
            which,
            correct,
            test.len(),
            auc(&gen, &imp),
            margin,
            dprime,
            gen.len(),
            imp.len()
        );
    }
    println!(
        "(the margin column is in each classifier's own units: cosine, or SVM decision value)"
    );
    Ok(())
}
