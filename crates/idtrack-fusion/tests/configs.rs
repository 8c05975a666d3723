//! The fusion and follower configs as a user writes them: partial TOML tables take the defaults,
//! a misspelt field is an error naming it, every default validates, and a bad value is an error
//! naming its field.
use idtrack_fusion::{
    AppearanceConfig, FaceDepthConfig, FirstFrameConfig, FollowConfig, FollowMode, ImprovedConfig,
    SnntsConfig,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;

/// The error of parsing `text` as `T`, which must fail.
fn parse_error<T: DeserializeOwned + Debug>(text: &str) -> String {
    toml::from_str::<T>(text)
        .expect_err("must be rejected")
        .to_string()
}

/// The default written out and read back is the default (every field is named in the file).
fn round_trips<T: Serialize + DeserializeOwned + Default + PartialEq + Debug>() {
    let text = toml::to_string(&T::default()).unwrap();
    assert_eq!(toml::from_str::<T>(&text).unwrap(), T::default(), "{text}");
}

#[test]
fn every_default_validates() {
    SnntsConfig::default().validate().unwrap();
    ImprovedConfig::default().validate().unwrap();
    AppearanceConfig::default().validate().unwrap();
    FollowConfig::default().validate().unwrap();
    for mode in [
        FollowMode::FaceTarget("alice".into()),
        FollowMode::FollowTarget("alice".into()),
    ] {
        FollowConfig::with_mode(mode).validate().unwrap();
    }
    FaceDepthConfig::default().validate().unwrap();
    FirstFrameConfig::default().validate().unwrap();
}

#[test]
fn defaults_round_trip_through_toml() {
    round_trips::<SnntsConfig>();
    round_trips::<ImprovedConfig>();
    round_trips::<AppearanceConfig>();
    round_trips::<FollowConfig>();
    round_trips::<FaceDepthConfig>();
    round_trips::<FirstFrameConfig>();
}

#[test]
fn an_empty_table_is_the_default() {
    assert_eq!(
        toml::from_str::<SnntsConfig>("").unwrap(),
        SnntsConfig::default()
    );
    assert_eq!(
        toml::from_str::<ImprovedConfig>("").unwrap(),
        ImprovedConfig::default()
    );
    assert_eq!(
        toml::from_str::<FollowConfig>("").unwrap(),
        FollowConfig::default()
    );
}

#[test]
fn a_partial_table_keeps_the_other_defaults() {
    let c: ImprovedConfig =
        toml::from_str("swap_radius_m = 0.0\n[appearance_regions]\nstride = 4\n").unwrap();
    assert_eq!(c.swap_radius_m, 0.0);
    assert_eq!(c.appearance_regions.stride, 4);
    assert_eq!(
        c.appearance_regions.half_width_m,
        AppearanceConfig::default().half_width_m
    );
    assert_eq!(c.max_gate_deg, ImprovedConfig::default().max_gate_deg);
    let f: FollowConfig = toml::from_str(
        "follow_distance_m = 1.5\nmode = { mode = \"follow_target\", name = \"alice\" }",
    )
    .unwrap();
    assert_eq!(f.mode, FollowMode::FollowTarget("alice".into()));
    assert_eq!(f.follow_distance_m, 1.5);
    assert_eq!(f.kp_linear, FollowConfig::default().kp_linear);
}

#[test]
fn a_misspelt_field_is_rejected_by_name() {
    for (e, bad) in [
        (
            parse_error::<SnntsConfig>("theta_thres = 20.0"),
            "theta_thres",
        ),
        (
            parse_error::<ImprovedConfig>("swap_radius = 0.5"),
            "swap_radius",
        ),
        (
            parse_error::<ImprovedConfig>("[appearance_regions]\nhalf_width = 0.1"),
            "half_width",
        ),
        (parse_error::<AppearanceConfig>("strides = 2"), "strides"),
        (
            parse_error::<FollowConfig>("follow_distance = 1.5"),
            "follow_distance",
        ),
        (
            parse_error::<FollowConfig>("mode = { mode = \"follow_target\", nam = \"alice\" }"),
            "nam",
        ),
        (parse_error::<FaceDepthConfig>("bin = 0.1"), "bin"),
        (parse_error::<FirstFrameConfig>("gate = 1.0"), "gate"),
    ] {
        // Structs say "unknown field `x`"; the follow mode's tagged table says "invalid value:
        // string "x", expected ...".
        let named = e.contains(&format!("unknown field `{bad}`"))
            || e.contains(&format!("invalid value: string \"{bad}\""));
        assert!(named, "{bad}: {e}");
    }
}

#[test]
fn a_bad_value_is_an_error_naming_the_field() {
    let e = |r: Result<(), idtrack_core::InputError>| r.unwrap_err().to_string();
    let cases = [
        (
            e(SnntsConfig {
                history_s: 0.0,
                ..Default::default()
            }
            .validate()),
            "history_s",
        ),
        (
            e(ImprovedConfig {
                handover_speed_mps: -1.0,
                ..Default::default()
            }
            .validate()),
            "handover_speed_mps",
        ),
        (
            e(ImprovedConfig {
                max_extrapolation_s: f64::NAN,
                ..Default::default()
            }
            .validate()),
            "max_extrapolation_s",
        ),
        (
            e(FollowConfig {
                min_name_confidence: 1.5,
                ..Default::default()
            }
            .validate()),
            "min_name_confidence",
        ),
        (
            e(FollowConfig {
                bearing_deadband_rad: -0.1,
                ..Default::default()
            }
            .validate()),
            "bearing_deadband_rad",
        ),
        (
            e(FaceDepthConfig {
                min_mode_fraction: 2.0,
                ..Default::default()
            }
            .validate()),
            "min_mode_fraction",
        ),
        (
            e(FaceDepthConfig {
                max_depth_m: 0.1,
                ..Default::default()
            }
            .validate()),
            "max_depth_m",
        ),
        (
            e(FirstFrameConfig {
                label_delay_s: -1.0,
                ..Default::default()
            }
            .validate()),
            "label_delay_s",
        ),
    ];
    for (msg, field) in cases {
        assert!(msg.contains(field), "{field}: {msg}");
    }
}
