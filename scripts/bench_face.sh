#!/usr/bin/env bash
# Face pipeline benchmark (issue 4): per-stage medians on one core for a 640x480 frame with one and
# with three faces (tract), then the same networks' calls run by onnxruntime from Python, as a ratio.
# onnxruntime (and tflite2onnx / ai-edge-litert for the TFLite MobileFaceNet) are installed into a
# virtualenv here, for the benchmark only. Needs the models: `idtrack models install`.
set -euo pipefail
cd "$(dirname "$0")/.."
ITERS="${ITERS:-30}"
OUT="${OUT:-$(mktemp -d)}"
cargo run --release -q -p idtrack-cli -- models install
# One core: tract is single-threaded; taskset also pins it (and onnxruntime) to one CPU.
PIN=""
if command -v taskset >/dev/null; then PIN="taskset -c 0"; fi
$PIN cargo run --release -q -p idtrack-face --example bench_face -- --iters "$ITERS" --out "$OUT"
VENV="${BENCH_VENV:-$HOME/.cache/idtrack/bench-venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check onnxruntime numpy tflite2onnx ai-edge-litert \
  || "$VENV/bin/python" -m pip install -q --disable-pip-version-check onnxruntime numpy ai-edge-litert
$PIN "$VENV/bin/python" scripts/bench_face_ort.py "$OUT/workload.json" --iters "$ITERS"
