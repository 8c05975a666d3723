#!/usr/bin/env bash
# All tests: installs what they need (face models, py-motmetrics for the parity test), then runs them.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
