//! The whole chain in closed loop on the simulator: tracker + face model + fusion + follower.
//! Short runs (20 s, camera at 10 Hz) so that the test takes seconds.
use idtrack_experiments::face_model::FaceModelParams;
use idtrack_experiments::runner::{model_faces, run_plan, Plan};
use idtrack_experiments::Method;

fn run(exp: &str, methods: Vec<Method>) -> idtrack_experiments::report::Results {
    let plan = Plan::short(exp, 20.0, Some(10.0), methods);
    let mut faces = model_faces(FaceModelParams::default_params());
    run_plan(&plan, &mut faces, &mut |_| {}).unwrap()
}

/// The paper's method and ours, each driving the robot: it ends within 1.5 m of the named target,
/// following it, and no laser return ever comes within the safety distance.
#[test]
fn follow_target_ends_near_the_target_and_never_too_close() {
    let safety = idtrack_fusion::FollowConfig::default().safety_distance_m;
    let r = run("exp5", vec![Method::Snnts, Method::Improved]);
    for m in ["snnts", "improved"] {
        let s = &r.runs["exp5"][m][0];
        let f = s.follow.as_ref().unwrap();
        assert!(
            f.final_target_distance_m < 1.5,
            "{m}: ended {} m from the target",
            f.final_target_distance_m
        );
        assert!(f.following_at_end, "{m}: {f:?}");
        assert!(f.min_clearance_m > safety, "{m}: {f:?}");
        assert!(
            s.metrics.as_ref().unwrap().identity.target_frames_correct > 0.8,
            "{m}"
        );
    }
}

#[test]
fn face_target_turns_to_the_target_and_open_loop_scores_every_method() {
    let r = run("exp3", vec![Method::Snnts]);
    let f = r.runs["exp3"]["snnts"][0].follow.clone().unwrap();
    assert!(f.following_at_end, "{f:?}");
    let r = run("exp1", Method::ALL.to_vec());
    for m in Method::ALL {
        let s = &r.runs["exp1"][m.key()][0];
        assert!(s.metrics.as_ref().unwrap().frames > 100);
        // Three people stand facing the robot, two at about 3 m, whose faces the recogniser
        // names (kit_harington at 3.9 m is rarely recognised, as with the real networks): every
        // method names those two correctly most of the time and never names anyone wrongly.
        for name in ["obama", "biden"] {
            let st = &s.metrics.as_ref().unwrap().identity.per_person[name];
            let share = st.correct as f64 / st.frames_present.max(1) as f64;
            assert!(share > 0.5, "{}: {name} correct in {share:.2}", m.key());
        }
        assert!(
            s.metrics.as_ref().unwrap().identity.frames_incorrect < 0.05,
            "{}: {:?}",
            m.key(),
            s.metrics.as_ref().unwrap().identity.frames_incorrect
        );
    }
}
