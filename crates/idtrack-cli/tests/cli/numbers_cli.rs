//! Every number flag refuses `nan`, `inf` and, where a quantity must be positive, zero, naming
//! the flag: clap's "invalid value" error, given before any work starts (`experiments --duration
//! nan` used to run every experiment at full length).

use crate::common::{failed, idtrack};

#[test]
fn non_finite_and_non_positive_numbers_are_refused_with_the_flag() {
    let cases: &[(&[&str], &str)] = &[
        (&["experiments", "--duration", "nan"], "--duration"),
        (&["experiments", "--camera-rate", "0"], "--camera-rate"),
        (
            &["sim", "--scenario", "exp1", "--snapshot-at", "nan"],
            "--snapshot-at",
        ),
        (
            &["sim", "--scenario", "exp1", "--duration=-1"],
            "--duration",
        ),
        (
            &["sim", "--scenario", "exp1", "--laser-rate", "inf"],
            "--laser-rate",
        ),
        (
            &["eval", "--gt", "a", "--hyp", "b", "--min-conf", "nan"],
            "--min-conf",
        ),
        (
            &["eval", "--gt", "a", "--hyp", "b", "--max-dist", "0"],
            "--max-dist",
        ),
        (
            &[
                "face",
                "identify",
                "--gallery",
                "g",
                "--threshold",
                "nan",
                "x.jpg",
            ],
            "--threshold",
        ),
        (
            &[
                "track-bag",
                "x.bag",
                "--out",
                "o.csv",
                "--laser-mount",
                "0,0,nan,0,0",
            ],
            "--laser-mount",
        ),
        (&["track-sim", "--seconds", "0"], "--seconds"),
        (&["legs", "train", "--max-range=-3"], "--max-range"),
    ];
    for (args, flag) in cases {
        let err = failed(idtrack().args(*args).output().unwrap());
        assert!(
            err.contains(flag) && err.contains("invalid value"),
            "{args:?}: {err}"
        );
    }
}
