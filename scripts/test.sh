#!/usr/bin/env bash
# All tests: installs what they need (face models, py-motmetrics for the parity test), then runs them.
set -euo pipefail
cd "$(dirname "$0")/.."
# idtrack-io interop test: Foxglove's reference MCAP reader decodes our recordings (tests/interop.rs).
python3 -m pip install --quiet --disable-pip-version-check mcap==1.6.0 mcap-ros1-support==0.9.0 jsonschema
cargo test --workspace --release
# idtrack-eval parity: `idtrack eval` equals py-motmetrics (installs motmetrics 1.4.0 into a venv; builds the CLI).
bash scripts/parity_motmetrics.sh
