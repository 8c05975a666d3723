//! `idtrack config`: the default configuration reads back as itself, a file names only what it
//! changes, and a misspelt field is an error naming the file and the field.

use crate::common::{failed, idtrack, succeeded};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("idtrack-config-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stdout(out: std::process::Output) -> String {
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_default_config_checks_as_itself_and_files_change_only_what_they_name() {
    let dir = tmp("default");
    let default = stdout(succeeded(
        idtrack().args(["config", "default"]).output().unwrap(),
        "config default",
    ));
    // The paper's theta_thres and the runtime's documented defaults are in it.
    assert!(default.contains("theta_thres_deg = 15.0"), "{default}");
    assert!(default.contains("method = \"hungarian\""), "{default}");
    let file = dir.join("default.toml");
    std::fs::write(&file, &default).unwrap();
    let back = stdout(succeeded(
        idtrack()
            .arg("config")
            .arg("check")
            .arg(&file)
            .output()
            .unwrap(),
        "config check",
    ));
    assert_eq!(back, default);

    let small = dir.join("small.toml");
    std::fs::write(
        &small,
        "[fusion]\nmethod = \"snnts\"\nsnnts.theta_thres_deg = 10.0\n",
    )
    .unwrap();
    let filled = stdout(succeeded(
        idtrack()
            .arg("config")
            .arg("check")
            .arg(&small)
            .output()
            .unwrap(),
        "config check",
    ));
    let changed: Vec<(&str, &str)> = default
        .lines()
        .zip(filled.lines())
        .filter(|(a, b)| a != b)
        .collect();
    assert_eq!(
        changed,
        [
            ("method = \"improved\"", "method = \"snnts\""),
            ("theta_thres_deg = 15.0", "theta_thres_deg = 10.0")
        ]
    );
}

#[test]
fn a_misspelt_field_or_a_bad_value_names_the_file_and_the_field() {
    let dir = tmp("bad");
    for (name, text, field) in [
        (
            "typo.toml",
            "[fusion.snnts]\ntheta_thres = 10.0\n",
            "theta_thres",
        ),
        ("section.toml", "[folow]\nmode = \"closest\"\n", "folow"),
        ("value.toml", "[faces]\nrate_hz = -1.0\n", "rate_hz"),
    ] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let err = failed(
            idtrack()
                .arg("config")
                .arg("check")
                .arg(&f)
                .output()
                .unwrap(),
        );
        assert!(err.contains(name) && err.contains(field), "{name}: {err}");
    }
    let err = failed(
        idtrack()
            .args(["config", "check"])
            .arg(dir.join("missing.toml"))
            .output()
            .unwrap(),
    );
    assert!(err.contains("missing.toml"), "{err}");
}
