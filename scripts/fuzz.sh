#!/usr/bin/env bash
# The long fuzz run: every parser target of crates/idtrack-fuzz for EXECS executions each
# (default one million), printing a table of executions and crashes per target. Crashing inputs
# go to fuzz-crashes/. The test suite runs the same targets briefly (3000 each).
#   scripts/fuzz.sh [EXECS] [extra idtrack-fuzz flags, e.g. --targets gallery --seed 7]
set -euo pipefail
cd "$(dirname "$0")/.."
execs="${1:-1000000}"
shift || true
cargo build --release -q -p idtrack-fuzz
bin="${CARGO_TARGET_DIR:-target}/release/idtrack-fuzz"
"$bin" --execs "$execs" "$@"
