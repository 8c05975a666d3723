#!/usr/bin/env bash
# Installs PyPI rosbags (pure Python: reads ROS1 bags and rosbag2 MCAP) into a venv, for the
# `idtrack export` interop test's peer (scripts/rosbags_peer.py). Idempotent.
# Usage: scripts/rosbags_venv.sh VENV_DIR
set -euo pipefail
exec bash "$(dirname "$0")/pinned_venv.sh" "${1:?usage: $0 VENV_DIR}" rosbags==0.11.9 \
    rosbags.highlevel rosbags.rosbag2.storage_mcap
