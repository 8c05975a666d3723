//! `idtrack face ...` end to end: the built binary on the repository's face photos with the real models
//! (installed by `idtrack models install`, as scripts/test.sh does). Outside CI a missing model or
//! photo skips with a message; with `CI=true` it fails.
//!
//! One test walks through a user's session (enrol, identify with JSON and drawings, forget,
//! choose the threshold from labelled photos, identify again) so that the models are loaded only
//! as often as a user would load them.
#![cfg(feature = "face")]

use idtrack_testdata::data_file;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::common::{face_models_or_skip, failed, idtrack, succeeded};

/// `idtrack face SUB --gallery GALLERY`, for the test to add the rest.
fn face(sub: &str, gallery: impl AsRef<std::ffi::OsStr>) -> Command {
    let mut c = idtrack();
    c.args(["face", sub, "--gallery"]).arg(gallery);
    c
}

/// The repository's photos, once the models (MTCNN, MobileFaceNet, RetinaFace) are installed;
/// None (skip) without models outside CI.
fn setup() -> Option<PathBuf> {
    use idtrack_face::models::{MOBILEFACENET, ONET, PNET, RETINAFACE, RNET};
    face_models_or_skip(&[PNET, RNET, ONET, MOBILEFACENET, RETINAFACE])?;
    Some(data_file("faces"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-face-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Stdout of a command that must succeed.
fn ok(out: Output, what: &str) -> String {
    String::from_utf8(succeeded(out, what).stdout).unwrap()
}

/// Names of one `identify --json` line, sorted.
fn names(line: &str) -> Vec<String> {
    let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
    let mut n: Vec<String> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            let b = f["box"].as_array().unwrap();
            assert_eq!(b.len(), 4);
            assert!(b[2].as_f64().unwrap() > 10.0 && b[3].as_f64().unwrap() > 10.0);
            assert_eq!(f["landmarks"].as_array().unwrap().len(), 5);
            let s = f["score"].as_f64().unwrap();
            assert!((-1.0..=1.0).contains(&s), "{s}");
            f["name"].as_str().unwrap().to_string()
        })
        .collect();
    n.sort();
    n
}

/// Who is in each test photo (from the data set's file names and a look at the pictures; the girl
/// in obama_and_biden.jpg is not enrolled).
const TEST: &[(&str, &[&str])] = &[
    ("alex_lacamoire1.jpg", &["alex_lacamoire"]),
    ("johnsnow_test1.jpg", &["kit_harington"]),
    ("kit_with_rose.jpg", &["kit_harington", "rose_leslie"]),
    ("obama1.jpg", &["obama"]),
    ("obama_and_biden.jpg", &["biden", "obama", "unknown"]),
];

fn identify_json(gallery: &Path, images: &[PathBuf], extra: &[&str]) -> Vec<Vec<String>> {
    let out = face("identify", gallery)
        .args(["--json", "-"])
        .args(extra)
        .args(images)
        .output()
        .unwrap();
    let text = ok(out, "face identify --json");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(lines.len(), images.len(), "{text}");
    lines.iter().map(|l| names(l)).collect()
}

fn decode_png(p: &Path) -> image::RgbImage {
    let bytes = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        p.display()
    );
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8()
}

#[test]
fn enroll_identify_draw_forget_threshold() {
    let Some(root) = setup() else {
        return;
    };
    let dir = tmp("session");
    let gallery = dir.join("team.gallery");

    // Enrol the training folder (<name>/ subfolders).
    let out = face("enroll", &gallery)
        .arg("--folder")
        .arg(root.join("knn_examples/train"))
        .output()
        .unwrap();
    let out = succeeded(out, "face enroll --folder");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("5 people"), "{err}");
    let list = ok(face("list", &gallery).output().unwrap(), "face list");
    for n in [
        "alex_lacamoire",
        "biden",
        "kit_harington",
        "obama",
        "rose_leslie",
    ] {
        assert!(list.contains(&format!("{n}: ")), "{list}");
    }
    // Embeddings only, owner-only permissions.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&gallery).unwrap().permissions().mode();
        assert_eq!(mode & 0o077, 0, "gallery mode {mode:o}");
    }

    // Identify every test photo as JSON, drawing each.
    let test: Vec<PathBuf> = TEST
        .iter()
        .map(|(f, _)| root.join("knn_examples/test").join(f))
        .collect();
    let draw = dir.join("out.png");
    let mut args = vec!["--draw", draw.to_str().unwrap()];
    let got = identify_json(&gallery, &test, &args);
    for ((file, want), got) in TEST.iter().zip(&got) {
        assert_eq!(got, want, "{file}");
    }
    // One drawing per image, a PNG of the input's size that differs from the input.
    for (file, _) in TEST {
        let stem = Path::new(file).file_stem().unwrap().to_string_lossy();
        let png = dir.join(format!("out_{stem}.png"));
        let drawn = decode_png(&png);
        let input = image::open(root.join("knn_examples/test").join(file))
            .unwrap()
            .to_rgb8();
        assert_eq!(drawn.dimensions(), input.dimensions(), "{file}");
        let changed = drawn
            .pixels()
            .zip(input.pixels())
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 100, "{file}: only {changed} pixels differ");
    }
    // A single image writes exactly the given path.
    args = vec!["--draw", draw.to_str().unwrap()];
    let one = identify_json(&gallery, &test[3..4], &args);
    assert_eq!(one, [["obama"]]);
    assert_eq!(
        decode_png(&draw).dimensions(),
        image::image_dimensions(&test[3]).unwrap()
    );

    // Forget Obama: he comes out unknown, everyone else is still named.
    let out = face("forget", &gallery).arg("obama").output().unwrap();
    succeeded(out, "face forget obama");
    let list = ok(face("list", &gallery).output().unwrap(), "face list");
    assert!(!list.contains("obama"), "{list}");
    // Forgetting someone who is not there is an error naming them.
    let out = face("forget", &gallery).arg("obama").output().unwrap();
    assert!(failed(out).contains("obama"));

    // Choose the threshold from labelled photos: enrolled people's test photos and Obama's (now
    // a stranger). Symlinks into the repository's data/, nothing copied.
    let lab = dir.join("labelled");
    for (person, file) in [
        ("obama", "knn_examples/test/obama1.jpg"),
        ("obama", "extra/obama3.jpg"),
        ("obama", "extra/obama-480p.jpg"),
        ("kit_harington", "knn_examples/test/johnsnow_test1.jpg"),
        ("alex_lacamoire", "knn_examples/test/alex_lacamoire1.jpg"),
    ] {
        let d = lab.join(person);
        std::fs::create_dir_all(&d).unwrap();
        let src = root.join(file);
        std::os::unix::fs::symlink(&src, d.join(src.file_name().unwrap())).unwrap();
    }
    let out = ok(
        face("threshold", &gallery)
            .arg("--write")
            .arg("--labelled")
            .arg(&lab)
            .output()
            .unwrap(),
        "face threshold --labelled",
    );
    eprintln!("{out}");
    assert!(out.contains("2 genuine, 5 impostor scores"), "{out}");
    assert!(out.contains("TPR") && out.contains("FPR") && out.contains("<- chosen"));
    let op = out
        .lines()
        .find(|l| l.starts_with("operating point:"))
        .unwrap_or_else(|| panic!("no operating point in\n{out}"));
    // "operating point: threshold T, TPR a, FPR b (...)": perfect separation on these photos.
    let nums: Vec<f64> = op
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|t| t.parse().ok())
        .collect();
    assert_eq!(nums.len(), 3, "{op}");
    assert_eq!((nums[1], nums[2]), (1.0, 0.0), "{op}");
    let list = ok(face("list", &gallery).output().unwrap(), "face list");
    assert!(
        list.contains(&format!("threshold {:.3}", nums[0])) && !list.contains("(default)"),
        "threshold not written: {list}"
    );
    // With the written threshold: Obama's photos are unknown, the others named.
    let photos: Vec<PathBuf> = [
        "knn_examples/test/obama1.jpg",
        "extra/obama3.jpg",
        "knn_examples/test/johnsnow_test1.jpg",
        "knn_examples/test/obama_and_biden.jpg",
    ]
    .iter()
    .map(|f| root.join(f))
    .collect();
    let got = identify_json(&gallery, &photos, &[]);
    assert_eq!(
        got,
        [
            vec!["unknown"],
            vec!["unknown"],
            vec!["kit_harington"],
            vec!["biden", "unknown", "unknown"]
        ]
    );
    // The same gallery with the RetinaFace detector names the same people.
    let got = identify_json(&gallery, &photos, &["--detector", "retinaface"]);
    assert_eq!(
        got,
        [
            vec!["unknown"],
            vec!["unknown"],
            vec!["kit_harington"],
            vec!["biden", "unknown", "unknown"]
        ]
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_galleries_and_images_are_clear_errors() {
    let Some(root) = setup() else {
        return;
    };
    let dir = tmp("errors");
    let img = root.join("knn_examples/test/obama1.jpg");
    // A corrupt gallery (random bytes) and a truncated one: the error names the file.
    let bad = dir.join("corrupt.gallery");
    std::fs::write(&bad, b"this is not a gallery at all, just text").unwrap();
    for args in [
        vec!["face", "identify", "--json", "-", "--gallery"],
        vec!["face", "list", "--gallery"],
        vec!["face", "forget", "--gallery"],
    ] {
        let mut c = idtrack();
        c.args(&args).arg(&bad);
        if args[1] == "identify" {
            c.arg(&img);
        } else if args[1] == "forget" {
            c.arg("obama");
        }
        let out = c.output().unwrap();
        assert!(!out.status.success(), "{args:?} accepted a corrupt gallery");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("corrupt.gallery"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // Enrolling into a corrupt gallery is refused and leaves the file as it was.
    let out = face("enroll", &bad)
        .args(["--person", "obama"])
        .arg(&img)
        .output()
        .unwrap();
    assert!(failed(out).contains("corrupt.gallery"));
    assert_eq!(
        std::fs::read(&bad).unwrap(),
        b"this is not a gallery at all, just text"
    );
    // A missing gallery and a missing image are named too.
    let out = face("list", dir.join("nope.gallery")).output().unwrap();
    assert!(failed(out).contains("nope.gallery"));
    // An unknown detector is refused with the flag named.
    let out = face("enroll", dir.join("g.gallery"))
        .args(["--detector", "haar", "--person", "x"])
        .arg(&img)
        .output()
        .unwrap();
    let err = failed(out);
    assert!(err.contains("--detector") && err.contains("haar"), "{err}");
    // A truncated real gallery: enrol one photo, cut the file, then list.
    let good = dir.join("one.gallery");
    ok(
        face("enroll", &good)
            .args(["--person", "obama"])
            .arg(&img)
            .output()
            .unwrap(),
        "face enroll --person",
    );
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&good, &bytes[..bytes.len() / 2]).unwrap();
    let out = face("list", &good).output().unwrap();
    assert!(failed(out).contains("one.gallery"));
    // An image that is not one.
    let notimg = dir.join("fake.jpg");
    std::fs::write(&notimg, b"not a jpeg").unwrap();
    std::fs::write(&good, &bytes).unwrap();
    let out = face("identify", &good).arg(&notimg).output().unwrap();
    let err = failed(out);
    assert!(
        err.contains("fake.jpg") && !err.contains("panicked"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Enrolments and erasures that run at the same time all take effect (the gallery is updated
/// under a lock), names that would break a CSV or a listing are refused, and people enrolled with
/// an expiry date that has come are not recognised and are erased by `face prune`.
#[test]
fn concurrent_changes_survive_names_are_checked_and_expired_people_pruned() {
    let Some(root) = setup() else {
        return;
    };
    let train = root.join("knn_examples/train");
    let dir = tmp("concurrent");
    let g = dir.join("team.gallery");
    let enrol = |name: &str, extra: &[&str]| {
        let mut c = face("enroll", &g);
        c.args(["--person", name]).args(extra);
        for p in std::fs::read_dir(train.join(name)).unwrap() {
            c.arg(p.unwrap().path());
        }
        c.spawn().unwrap()
    };
    let listed = || ok(face("list", &g).output().unwrap(), "face list");
    // Two enrolments at once: both people are in the gallery afterwards.
    let (a, b) = (enrol("obama", &[]), enrol("biden", &[]));
    for child in [a, b] {
        succeeded(child.wait_with_output().unwrap(), "face enroll");
    }
    let l = listed();
    assert!(l.contains("obama: ") && l.contains("biden: "), "{l}");
    // An erasure while another enrolment runs: the erased person stays erased.
    let c = enrol("kit_harington", &[]);
    succeeded(
        face("forget", &g).arg("biden").output().unwrap(),
        "face forget",
    );
    succeeded(c.wait_with_output().unwrap(), "face enroll");
    let l = listed();
    assert!(
        l.contains("obama: ") && l.contains("kit_harington: "),
        "{l}"
    );
    assert!(!l.contains("biden"), "biden came back: {l}");
    // Names with separators or control characters are refused before any work.
    for bad in ["a,b", "x\ny", "../etc", "unknown"] {
        let err = failed(
            face("enroll", &g)
                .args(["--person", bad])
                .arg(train.join("obama/obama.jpg"))
                .output()
                .unwrap(),
        );
        assert!(err.contains("person name"), "{bad:?}: {err}");
    }
    // Expired people are not recognised, are marked in the listing and are erased by prune.
    succeeded(
        enrol("rose_leslie", &["--expires", "2000-01-01"])
            .wait_with_output()
            .unwrap(),
        "face enroll --expires",
    );
    assert!(listed().contains("rose_leslie: ") && listed().contains("EXPIRED 2000-01-01"));
    let rose = root.join("knn_examples/test/kit_with_rose.jpg");
    let seen = identify_json(&g, &[rose], &[]);
    assert!(seen[0].contains(&"kit_harington".to_string()), "{seen:?}");
    assert!(!seen[0].contains(&"rose_leslie".to_string()), "{seen:?}");
    let out = succeeded(face("prune", &g).output().unwrap(), "face prune");
    assert!(String::from_utf8_lossy(&out.stderr).contains("rose_leslie: expired, erased"));
    assert!(!listed().contains("rose_leslie"));
    let err = failed(
        face("enroll", &g)
            .args(["--person", "obama", "--expires", "2030-13-01"])
            .arg(train.join("obama/obama.jpg"))
            .output()
            .unwrap(),
    );
    assert!(err.contains("--expires"), "{err}");
}

/// Two images of the same name in different folders would be drawn onto one file: refused.
#[test]
fn face_drawings_never_collide_or_overwrite_a_photo() {
    let dir = std::env::temp_dir().join(format!("idtrack-face-draw-{}", std::process::id()));
    for sub in ["a", "b"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
        std::fs::write(dir.join(sub).join("x.jpg"), b"not read").unwrap();
    }
    let g = dir.join("g.gallery");
    let err = failed(
        idtrack()
            .args(["face", "identify", "--gallery"])
            .arg(&g)
            .arg("--draw")
            .arg(dir.join("out.png"))
            .arg(dir.join("a/x.jpg"))
            .arg(dir.join("b/x.jpg"))
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("out_x.png") && err.contains("same name"),
        "{err}"
    );
    let photo = dir.join("a/x.jpg");
    let err = failed(
        idtrack()
            .args(["face", "identify", "--gallery"])
            .arg(&g)
            .arg("--draw")
            .arg(&photo)
            .arg(&photo)
            .output()
            .unwrap(),
    );
    assert!(err.contains("--draw") && err.contains("input"), "{err}");
    assert_eq!(std::fs::read(&photo).unwrap(), b"not read");
}
