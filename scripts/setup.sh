#!/usr/bin/env bash
# Set up weirsph on a fresh Debian machine: gfortran (apt), a virtual environment in .venv
# with the build tools, runtime packages and Dask for sweeps (PyPI), and an editable install of weirsph.
# Safe to run again: each step is skipped when already done.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v gfortran >/dev/null 2>&1; then
  echo "setup: installing gfortran (apt)" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq gfortran >/dev/null
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv" >&2
  "$PY" -m venv .venv
fi
export PATH="$PWD/.venv/bin:$PATH"

# dask[distributed] is optional for users (pip install weirsph[sweep]) but the tests run
# sweeps on a LocalCluster, so the development environment has it; hypothesis drives the
# property-based tests, pytest-xdist spreads the suite over the cores, vtk (optional for users) reads the XDMF index as ParaView does
if ! python -c "import weirsph._core, h5py, matplotlib, shapely, pytest, xdist, distributed, hypothesis, vtkmodules.vtkIOXdmf2" >/dev/null 2>&1; then
  echo "setup: installing build tools and packages into .venv (pip)" >&2
  python -m pip install -q --upgrade pip
  python -m pip install -q "numpy>=2.0" "meson>=1.1" "meson-python>=0.15" ninja h5py matplotlib shapely pytest pytest-xdist \
    "dask[distributed]" hypothesis vtk
  echo "setup: building weirsph (meson-python, editable)" >&2
  python -m pip install -q --no-build-isolation -e .
fi
