#!/usr/bin/env bash
# Installs PyPI rosbags (pure Python: reads ROS1 bags and rosbag2 MCAP) into a venv, for the
# `idtrack export` interop test's peer (scripts/rosbags_peer.py). Idempotent.
# Usage: scripts/rosbags_venv.sh VENV_DIR
set -euo pipefail
venv="${1:?usage: $0 VENV_DIR}"
pin=rosbags==0.11.9
if ! "$venv/bin/python" -c 'import rosbags.highlevel' 2>/dev/null \
    || [[ "$("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("rosbags"))')" != "${pin#*==}" ]]; then
    echo "rosbags: installing $pin into $venv"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$pin"
fi
"$venv/bin/python" -c 'import rosbags.highlevel, rosbags.rosbag2.storage_mcap'
