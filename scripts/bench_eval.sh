#!/usr/bin/env bash
# Benchmark: `idtrack eval` against py-motmetrics 1.4.0 on the same large input (default 10,000
# frames x 20 people, positions, 0.75 m gate), end to end (process start, file reading, scoring),
# as a ratio of medians. Also checks that both give the same metrics.
# Env: FRAMES, OBJECTS, RUNS_RUST (default 10), RUNS_PY (default 3), IDTRACK_BIN, MOTMETRICS_VENV.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
venv="${MOTMETRICS_VENV:-$target/motmetrics-venv}"
frames="${FRAMES:-10000}"
objects="${OBJECTS:-20}"

if ! "$venv/bin/python" -c 'import motmetrics' 2>/dev/null; then
    # Same pinned install as the parity test.
    PARITY_CASES=0 IDTRACK_BIN=/bin/true bash scripts/parity_motmetrics.sh >/dev/null || true
fi
bin="${IDTRACK_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet -p idtrack-cli
    bin="$target/release/idtrack"
fi
dir="$target/bench-eval/${frames}x${objects}"
if [[ ! -f "$dir/hyp.csv" ]]; then
    "$venv/bin/python" scripts/motmetrics_parity.py gen-large --frames "$frames" --objects "$objects" --out "$dir"
fi
"$venv/bin/python" scripts/motmetrics_parity.py bench --idtrack "$bin" --dir "$dir" \
    --runs-rust "${RUNS_RUST:-10}" --runs-py "${RUNS_PY:-3}"
