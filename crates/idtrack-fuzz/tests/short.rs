//! The short fuzz run of the test suite: every target, a few thousand mutants each, no panic.
//! (`scripts/fuzz.sh` runs a million per target.)

use idtrack_fuzz::{fuzz, targets, Budget, Scratch};

#[test]
fn no_parser_panics_on_mutated_input() {
    let scratch = Scratch::new("test").unwrap();
    let all = targets::all(&scratch).unwrap();
    assert!(all.len() >= 10, "{} targets", all.len());
    let mut failures = Vec::new();
    for t in &all {
        assert!(!t.seeds.is_empty(), "{}: no seeds", t.name);
        let r = fuzz(
            t,
            &scratch,
            Budget {
                executions: 3_000,
                time: None,
                seed: 20261222,
            },
        );
        assert_eq!(r.executions, 3_000, "{}", t.name);
        for c in &r.crashes {
            failures.push(format!(
                "{}: {} (input of {} bytes)",
                t.name,
                c.message,
                c.input.len()
            ));
        }
    }
    assert!(failures.is_empty(), "panics:\n{}", failures.join("\n"));
}

/// The harness itself catches a panic and keeps the input (so a silent harness cannot pass).
#[test]
fn a_panicking_parser_is_reported() {
    let scratch = Scratch::new("self").unwrap();
    let t = idtrack_fuzz::Target {
        name: "self_check",
        about: "",
        seeds: vec![b"abc".to_vec()],
        run: Box::new(|b, _| {
            if b.len() != 3 {
                panic!("length {}", b.len());
            }
        }),
    };
    let r = fuzz(
        &t,
        &scratch,
        Budget {
            executions: 200,
            time: None,
            seed: 3,
        },
    );
    assert!(!r.crashes.is_empty());
    assert!(r.crashes[0].message.starts_with("length"));
}
