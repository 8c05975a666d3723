//! Score two files with the library alone (what `idtrack eval` does, without the rest of idtrack):
//! `cargo run --release -p idtrack-eval --example eval_files -- eval --gt GT --hyp HYP
//!  [--format motchallenge|positions] [--iou T | --max-dist M] [--json]`.
use idtrack_eval::files::{evaluate_files, EvalOptions, Format};

fn main() {
    let mut args = std::env::args().skip(1).peekable();
    if args.peek().map(String::as_str) == Some("eval") {
        args.next();
    }
    let (mut gt, mut hyp, mut json) = (None, None, false);
    let mut opts = EvalOptions::default();
    while let Some(a) = args.next() {
        let mut val = || {
            args.next()
                .unwrap_or_else(|| fail(&format!("{a} needs a value")))
        };
        match a.as_str() {
            "--gt" => gt = Some(val()),
            "--hyp" => hyp = Some(val()),
            "--format" => {
                opts.format = Some(match val().as_str() {
                    "motchallenge" => Format::MotChallenge,
                    "positions" => Format::Positions,
                    f => fail(&format!("unknown format {f}")),
                })
            }
            "--iou" => opts.iou = Some(val().parse().unwrap_or_else(|_| fail("bad --iou"))),
            "--max-dist" => {
                opts.max_dist = Some(val().parse().unwrap_or_else(|_| fail("bad --max-dist")))
            }
            "--target" => opts.target = Some(val()),
            "--json" => json = true,
            _ => fail(&format!("unknown argument {a}")),
        }
    }
    let (Some(gt), Some(hyp)) = (gt, hyp) else {
        fail("--gt and --hyp are required")
    };
    match evaluate_files(gt.as_ref(), hyp.as_ref(), &opts) {
        Ok(r) if json => println!("{}", r.to_json()),
        Ok(r) => print!("{}", r.table()),
        Err(e) => fail(&e.to_string()),
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(1)
}
