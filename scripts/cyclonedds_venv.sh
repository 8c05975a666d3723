#!/usr/bin/env bash
# Installs Cyclone DDS's Python binding (PyPI cyclonedds, a binary wheel with the C library inside)
# into a venv, for the `idtrack node` interop test's ROS 2 peer (scripts/ros2_peer.py) and for
# remaking the CDR fixtures (scripts/ros2_golden.py). Idempotent.
# Usage: scripts/cyclonedds_venv.sh VENV_DIR
set -euo pipefail
venv="${1:?usage: $0 VENV_DIR}"
pin=cyclonedds==11.0.1
if ! "$venv/bin/python" -c 'import cyclonedds.__library__' 2>/dev/null \
    || [[ "$("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("cyclonedds"))')" != "${pin#*==}" ]]; then
    echo "cyclonedds: installing $pin into $venv"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$pin"
fi
"$venv/bin/python" -c 'import cyclonedds.domain'
