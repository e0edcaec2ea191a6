#!/usr/bin/env bash
# Create .venv (Python 3.11) and install the package with ROS 2 Jazzy from PyPI wheels.
# Idempotent: re-run it after changing the package (it reinstalls with `pip install .`).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
  touch .venv/COLCON_IGNORE  # keep colcon from looking for packages in the venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -r requirements-ros.txt -r requirements-dev.txt
# setuptools packs whatever build/lib holds into the wheel: a module since moved or
# removed (core/'s flat files before its folders) would be installed again.
rm -rf build
.venv/bin/python -m pip install -q .
