#!/usr/bin/env bash
# Setup step (optional): a Python venv with the tools researchers compare nlslam with, which the
# interoperability tests run for real (no mocks): evo (`evo_ape` on `--tum` trajectories), GTSAM's
# Python bindings (`readG2o` on `nlslam solve --out` files), gymnasium (`check_env` on the Python
# package's `nlslam.Env`), numpy, pytest and maturin (builds the package, `python/`).
#
#   tools/fetch-pytools.sh            # into ~/.cache/nlslam/pytools
#   NLSLAM_PYTOOLS=/some/dir tools/fetch-pytools.sh
#
# Pinned versions (what PyPI offered on 2026-12-22). Idempotent: a venv whose pins all import is
# left alone. Needs python3 (3.9 or newer, with venv) and network access to PyPI. The tests find
# the venv at $NLSLAM_PYTOOLS or ~/.cache/nlslam/pytools; without it they skip and say so, and
# with CI=true they fail.
set -euo pipefail

DEST="${NLSLAM_PYTOOLS:-${HOME}/.cache/nlslam/pytools}"
PYTHON="${PYTHON:-python3}"
PINS=(evo==1.38.1 "gtsam==4.3.*" gymnasium==1.4.0 numpy==2.4.6 pytest==9.2.0 maturin==1.16.0)

check() {
    "$DEST/bin/python" - <<'PY' 2>/dev/null
import evo, gtsam, gymnasium, numpy, pytest, maturin  # noqa: F401
PY
    [[ -x "$DEST/bin/evo_ape" && -x "$DEST/bin/maturin" ]]
}

if [[ -x "$DEST/bin/python" ]] && check; then
    echo "fetch-pytools: $DEST is complete"
    exit 0
fi
"$PYTHON" -m venv "$DEST" || {
    echo "fetch-pytools: $PYTHON cannot make a venv (Debian: apt-get install python3-venv)" >&2
    exit 1
}
"$DEST/bin/python" -m pip install --quiet --upgrade pip
"$DEST/bin/python" -m pip install --quiet "${PINS[@]}"
check || { echo "fetch-pytools: $DEST: the tools do not import after install" >&2; exit 1; }
echo "fetch-pytools: evo, gtsam, gymnasium, numpy, pytest, maturin in $DEST"
"$DEST/bin/python" -m pip list 2>/dev/null | grep -Ei '^(evo|gtsam|gymnasium|numpy|pytest|maturin) '
