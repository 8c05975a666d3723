#!/usr/bin/env bash
# Parity test: `idtrack eval` must give the same numbers as py-motmetrics (counts exact, ratios to
# 1e-9) on the TUD-Campus / TUD-Stadtmitte files shipped in the motmetrics wheel and on random
# position scenarios (crossings, swaps, gaps, clutter, many objects; seeded, so reproducible).
#
# py-motmetrics is installed from PyPI into a venv (not a build dependency), pinned to versions
# that work together: motmetrics 1.4.0 uses numpy 1.x APIs (np.asfarray), so numpy < 2.
# Env: IDTRACK_BIN (use this binary instead of building), MOTMETRICS_VENV (venv location),
#      PARITY_CASES (number of random scenarios, default 30).
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"
venv="${MOTMETRICS_VENV:-$target/motmetrics-venv}"
pins=(motmetrics==1.4.0 numpy==1.26.4 pandas==2.2.2 scipy==1.13.1)

if ! "$venv/bin/python" -c 'import motmetrics, numpy; assert numpy.__version__ == "1.26.4"' 2>/dev/null; then
    echo "parity: installing ${pins[*]} into $venv"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "${pins[@]}"
fi

bin="${IDTRACK_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --release --quiet -p idtrack-cli
    bin="$target/release/idtrack"
fi

"$venv/bin/python" scripts/motmetrics_parity.py parity --idtrack "$bin" --cases "${PARITY_CASES:-30}"
