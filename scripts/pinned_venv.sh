#!/usr/bin/env bash
# Installs one pinned PyPI package into a venv for a test's peer, unless the venv already has that
# version importable. Idempotent.
# Usage: scripts/pinned_venv.sh VENV_DIR PACKAGE==VERSION IMPORT_CHECK...
set -euo pipefail
venv="${1:?usage: $0 VENV_DIR PACKAGE==VERSION IMPORT_CHECK...}"
pin="${2:?usage: $0 VENV_DIR PACKAGE==VERSION IMPORT_CHECK...}"
shift 2
first="${1:?usage: $0 VENV_DIR PACKAGE==VERSION IMPORT_CHECK...}"
if ! "$venv/bin/python" -c "import $first" 2>/dev/null \
    || [[ "$("$venv/bin/python" -c "import importlib.metadata as m; print(m.version('${pin%%==*}'))")" != "${pin#*==}" ]]; then
    echo "${pin%%==*}: installing $pin into $venv"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$pin"
fi
for module in "$@"; do
    "$venv/bin/python" -c "import $module"
done
