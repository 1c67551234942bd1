#!/usr/bin/env bash
# Wheels for a GPU machine without network (a cluster's compute node, a lent machine) whose Python
# already holds torch, numpy, scipy, matplotlib, pyyaml, tqdm, tensorboard, cloudpickle and
# typing-extensions: the four packages the GPU check (benchmarks/gpu_check.py) needs beyond those,
# built here for the target's Python.
#
#   bash benchmarks/offline_wheels.sh PYTHON OUTDIR
#
# PYTHON is an interpreter of the target's Python version (X.Y) with pip, on this machine, which
# has network and a C++ compiler; OUTDIR receives
#   pybullet-3.2.7-cpXY-*.whl   built from the sdist (PyPI has no pybullet wheel past cp311) beside
#                               numpy, slimmed to the pybullet module alone, debug symbols stripped
#                               (~3 MB, not 100 MB)
#   scikit_fmm-*.whl            built from the sdist (PyPI has only Windows wheels of it)
#   gymnasium-*.whl, farama_notifications-*.whl   (pure Python)
# NUMPY: the target's numpy version, which pybullet is built beside (default 2.5.2). On the target,
# from the repository's root (environment.md, GPU notes):
#   DGNAV_COMMIT=<commit> bash benchmarks/gpu_check_offline.sh OUTDIR RESULTS_DIR   # OUTDIR: these wheels
set -euo pipefail
if [ $# -ne 2 ]; then
    sed -n 2,18p "$0" >&2
    exit 2
fi
python=$1
out=$(mkdir -p "$2" && cd "$2" && pwd)
build=$(mktemp -d)
trap 'rm -rf "$build"' EXIT
"$python" -m pip --version >/dev/null
# pybullet's setup.py compiles its numpy support only where it can import numpy: build it without
# isolation, beside the target's numpy (NUMPY, default the lent image's 2.5.2); without it
# getCameraImage returns Python tuples, ~6x slower
"$python" -m pip install -q "numpy==${NUMPY:-2.5.2}" setuptools wheel
"$python" -m pip wheel -q --no-cache-dir --no-deps --no-build-isolation -w "$build" "pybullet==3.2.7"  # not a cached build
"$python" -m pip wheel -q --no-deps -w "$build" "scikit-fmm==2025.6.23"
"$python" -m pip download -q --no-deps -d "$out" "gymnasium==1.4.0" "farama-notifications==0.0.6"
mv "$build"/scikit_fmm-*.whl "$out"/
# pybullet's wheel holds pybullet_data, pybullet_envs, ... (dgnav uses none) and a 108 MB unstripped
# module: keep the module and the wheel's metadata; `wheel pack` writes the RECORD anew
"$python" -m wheel unpack -d "$build/unpacked" "$build"/pybullet-*.whl
tree=$(echo "$build"/unpacked/pybullet-*)
find "$tree" -mindepth 1 -maxdepth 1 ! -name 'pybullet.*.so' ! -name '*.dist-info' -exec rm -rf {} +
strip --strip-unneeded "$tree"/pybullet.*.so
echo pybullet >"$tree"/pybullet-*.dist-info/top_level.txt
"$python" -m wheel pack -d "$out" "$tree" >/dev/null
ls -l "$out"
