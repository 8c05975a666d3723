//! Reading files: formats, empty files and frames, and errors that name the file and line.

use idtrack_eval::files::{evaluate_files, read_motchallenge, read_positions, EvalOptions, Format};
use idtrack_eval::EvalError;
use std::path::PathBuf;

fn write(dir: &tempdir::Dir, name: &str, text: &str) -> PathBuf {
    let p = dir.0.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

mod tempdir {
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new(tag: &str) -> Dir {
            let p = std::env::temp_dir().join(format!("idtrack-eval-{tag}-{}", std::process::id()));
            std::fs::create_dir_all(&p).unwrap();
            Dir(p)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn positions_with_names_empty_frames_and_identity() {
    let d = tempdir::Dir::new("pos");
    let gt = write(
        &d,
        "gt.csv",
        "frame,id,x,y,z,name\n0,1,0.0,0.0,1.7,alice\n0,2,3.0,0.0,1.6,bob\n1,,,,,\n2,1,0.0,0.0,,alice\n",
    );
    let hyp = write(
        &d,
        "hyp.csv",
        "# tracker output\nname,frame,x,y,id\nalice,0,0.25,0.0,7\n,0,3.0,0.5,8\n\nbob,2,0.0,0.0,7\n",
    );
    let r = evaluate_files(
        &gt,
        &hyp,
        &EvalOptions {
            target: Some("alice".into()),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.format, Format::Positions);
    assert_eq!(r.threshold, 0.75);
    let m = &r.mot;
    // Frame 1 exists only as an empty-frame marker and still counts.
    assert_eq!(m.num_frames, 3);
    assert_eq!(
        (
            m.num_objects,
            m.num_matches,
            m.num_misses,
            m.num_false_positives
        ),
        (3, 3, 0, 0)
    );
    let id = r.identity.as_ref().unwrap();
    // Frame 0: alice correct, bob unidentified (unnamed track) -> missed; frame 2: alice's
    // position is named "bob" -> incorrect.
    assert_eq!(
        (
            id.num_frames_all_correct,
            id.num_frames_missed,
            id.num_frames_incorrect
        ),
        (0, 1, 1)
    );
    assert_eq!(id.target_frames_correct, 0.5);
    let json = r.to_json();
    assert_eq!(json["num_frames"], 3);
    assert_eq!(json["target_frames_incorrect"], 0.5);
    assert!(r.table().contains("MOTA"));
}

#[test]
fn motchallenge_reads_like_py_motmetrics() {
    let d = tempdir::Dir::new("mot");
    let gt = write(
        &d,
        "gt.txt",
        "1,1,11,21,10,10,1,-1,-1,-1\n1,2,101,101,10,10,1,-1,-1,-1\n2 1 12 21 10 10 1 -1 -1 -1\n",
    );
    let hyp = write(
        &d,
        "hyp.txt",
        "1,5,13,21,10,10,0.9\n1,6,500,500,10,10,-5\n2,5,12,21,10,10\n",
    );
    let s = read_motchallenge(&hyp, -1.0).unwrap();
    assert_eq!(
        (s.rows, s.skipped_low_confidence),
        (3, 1),
        "conf -5 < -1 is dropped (py default)"
    );
    let r = evaluate_files(&gt, &hyp, &EvalOptions::default()).unwrap();
    assert_eq!(r.format, Format::MotChallenge);
    let m = &r.mot;
    assert_eq!(
        (m.num_matches, m.num_misses, m.num_false_positives),
        (2, 1, 0)
    );
    // Frame 1: shift 2 px -> IoU 80/120; frame 2: identical boxes.
    assert!((m.motp - (1.0 - 80.0 / 120.0) / 2.0).abs() < 1e-12);
    // A distance gate makes no sense for boxes.
    let e = evaluate_files(
        &gt,
        &hyp,
        &EvalOptions {
            max_dist: Some(1.0),
            ..Default::default()
        },
    );
    assert!(matches!(
        e,
        Err(EvalError::Config {
            field: "max_dist",
            ..
        })
    ));
}

#[test]
fn empty_files() {
    let d = tempdir::Dir::new("empty");
    let gt = write(&d, "gt.csv", "frame,id,x,y\n0,1,0,0\n1,1,0,0\n");
    let empty = write(&d, "empty.csv", "");
    let header_only = write(&d, "header.csv", "frame,id,x,y\n");
    for hyp in [&empty, &header_only] {
        let r = evaluate_files(
            &gt,
            hyp,
            &EvalOptions {
                format: Some(Format::Positions),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(
            (r.mot.num_frames, r.mot.num_misses, r.mot.mota),
            (2, 2, 0.0)
        );
    }
    let r = evaluate_files(
        &empty,
        &empty,
        &EvalOptions {
            format: Some(Format::Positions),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.mot.num_frames, 0);
    assert!(read_motchallenge(&empty, -1.0).unwrap().frames.is_empty());
}

#[test]
fn malformed_rows_name_file_and_line() {
    let d = tempdir::Dir::new("bad");
    let cases = [
        ("frame,id,x,y\n0,1,0,0\n0,2,abc,0\n", 3, "`x`"),
        ("frame,id,x,y\n0,1,0,0\n1,1,NaN,0\n", 3, "not finite"),
        (
            "frame,id,x,y\n0,1,0,0\n0,1,1,1\n",
            3,
            "appears twice in frame 0 (first on line 2)",
        ),
        ("frame,id,x,y\n0,1.5,0,0\n", 2, "not an integer"),
        ("frame,id,x,y\n0,-3,0,0\n", 2, "negative"),
        ("frame,id,x,y\n0,1,,0\n", 2, "`x` is empty"),
        ("frame,id,x,y\n0,1,0,0,9\n", 2, "header has 4"),
        ("frame,ident,x,y\n0,1,0,0\n", 1, "no `id` column"),
        ("frame,id,x,y\n,1,0,0\n", 2, "`frame` is empty"),
    ];
    for (i, (text, line, msg)) in cases.iter().enumerate() {
        let p = write(&d, &format!("c{i}.csv"), text);
        let e = read_positions(&p).unwrap_err();
        let s = e.to_string();
        assert!(
            matches!(e, EvalError::Parse { line: l, .. } if l == *line),
            "case {i}: {s}"
        );
        assert!(
            s.contains(&format!("c{i}.csv:{line}:")) && s.contains(msg),
            "case {i}: {s}"
        );
    }
    let p = write(&d, "m.txt", "1,1,10,10,5\n");
    let s = read_motchallenge(&p, -1.0).unwrap_err().to_string();
    assert!(
        s.contains("m.txt:1:") && s.contains("at least 6 fields"),
        "{s}"
    );
    let missing = d.0.join("nope.csv");
    let e = evaluate_files(&missing, &missing, &EvalOptions::default()).unwrap_err();
    assert!(e.to_string().contains("nope.csv"), "{e}");
    // Ground truth must name every person once names are used.
    let g = write(&d, "g.csv", "frame,id,x,y,name\n0,1,0,0,\n");
    let h = write(&d, "h.csv", "frame,id,x,y,name\n0,1,0,0,a\n");
    let e = evaluate_files(&g, &h, &EvalOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("g.csv:2:") && e.contains("name"), "{e}");
}

/// The format is detected through a UTF-8 byte-order mark, and an empty file takes the other
/// file's format (it says nothing about its own).
#[test]
fn a_byte_order_mark_and_an_empty_file_do_not_confuse_the_format() {
    let d = tempdir::Dir::new("bom");
    let gt = write(&d, "gt.csv", "\u{feff}frame,id,x,y\n0,1,0,0\n1,1,0,0\n");
    let hyp = write(&d, "hyp.csv", "frame,id,x,y\n0,7,0.1,0\n1,7,0.1,0\n");
    let empty = write(&d, "empty.csv", "");
    let r = evaluate_files(&gt, &hyp, &EvalOptions::default()).unwrap();
    assert_eq!((r.mot.num_matches, r.mot.num_misses), (2, 0));
    let r = evaluate_files(&empty, &hyp, &EvalOptions::default()).unwrap();
    assert_eq!((r.mot.num_objects, r.mot.num_false_positives), (0, 2));
    let r = evaluate_files(&gt, &empty, &EvalOptions::default()).unwrap();
    assert_eq!(r.mot.num_misses, 2);
}

#[test]
fn a_header_naming_a_column_twice_is_refused() {
    let d = tempdir::Dir::new("dupcol");
    let f = write(&d, "dup.csv", "frame,id,x,y,x\n0,1,0,0,5\n");
    let e = read_positions(&f).unwrap_err().to_string();
    assert!(e.contains("dup.csv") && e.contains("`x` twice"), "{e}");
}
