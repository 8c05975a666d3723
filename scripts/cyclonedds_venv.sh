#!/usr/bin/env bash
# Installs Cyclone DDS's Python binding (PyPI cyclonedds, a binary wheel with the C library inside)
# into a venv, for the `idtrack node` interop test's ROS 2 peer (scripts/ros2_peer.py) and for
# remaking the CDR fixtures (scripts/ros2_golden.py). Idempotent.
# Usage: scripts/cyclonedds_venv.sh VENV_DIR
set -euo pipefail
exec bash "$(dirname "$0")/pinned_venv.sh" "${1:?usage: $0 VENV_DIR}" cyclonedds==11.0.1 \
    cyclonedds.__library__ cyclonedds.domain
