#!/usr/bin/env bash
# Face pipeline benchmark (issue 4): per-stage medians on one core for a 640x480 frame with one and
# with three faces (tract), for MTCNN and RetinaFace, then the same networks' calls run by
# onnxruntime from Python, as a ratio. Every figure is given twice: wall time and the thread's CPU
# time (the latter leaves out waiting for a core when the machine is shared); the load average is
# printed with each table. Extra arguments go to the Rust benchmark, e.g.
#   scripts/bench_face.sh --detector retinaface --min-face 32
# onnxruntime (and tflite2onnx / ai-edge-litert for the TFLite MobileFaceNet) are installed into a
# virtualenv here, for the benchmark only. Needs the models: `idtrack models install`.
# Which ops of one network take the time (per-node profile, one core):
#   taskset -c 0 cargo run --release -p idtrack-cli -- diagnose profile-net \
#     ~/.cache/idtrack/models/MobileFaceNet.tflite --shape 1,112,112,3
set -euo pipefail
cd "$(dirname "$0")/.."
ITERS="${ITERS:-30}"
OUT="${OUT:-$(mktemp -d)}"
cargo run --release -q -p idtrack-cli -- models install
# One core: tract is single-threaded; taskset also pins it (and onnxruntime) to one CPU.
PIN=""
if command -v taskset >/dev/null; then PIN="taskset -c 0"; fi
uptime
$PIN cargo run --release -q -p idtrack-cli -- bench face --iters "$ITERS" --out "$OUT" "$@"
VENV="${BENCH_VENV:-$HOME/.cache/idtrack/bench-venv}"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --disable-pip-version-check onnxruntime numpy tflite2onnx ai-edge-litert \
  || "$VENV/bin/python" -m pip install -q --disable-pip-version-check onnxruntime numpy ai-edge-litert
$PIN "$VENV/bin/python" scripts/bench_face_ort.py "$OUT/workload.json" --iters "$ITERS"
