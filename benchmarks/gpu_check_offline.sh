#!/usr/bin/env bash
# The GPU check on a machine without network, from the source tree: installs the wheels that
# benchmarks/offline_wheels.sh built (pybullet, scikit-fmm, gymnasium, farama-notifications) into a
# temporary folder, puts it and src/ on PYTHONPATH, and runs benchmarks/gpu_check.sh, its table to
# OUTDIR/gpu_check.md and its whole output to OUTDIR/gpu_check.log.
#
#   DGNAV_COMMIT=<commit> bash benchmarks/gpu_check_offline.sh WHEELS OUTDIR [gpu_check.py options]
#
# PYTHON is the interpreter that holds torch (default python3). DGNAV_COMMIT names the commit where
# the copy of the tree has no .git. Exit status: gpu_check's (1 if a part failed, 124 at its time limit).
set -euo pipefail
if [ $# -lt 2 ]; then
    sed -n 2,10p "$0" >&2
    exit 2
fi
cd "$(dirname "$0")/.."
wheels=$1
out=$2
shift 2
python=${PYTHON:-python3}
site=$(mktemp -d)
trap 'rm -rf "$site"' EXIT
mkdir -p "$out"
"$python" -m pip install -q --no-index --no-deps --no-compile --target "$site" "$wheels"/*.whl
export PYTHONPATH="$site:$PWD/src${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
{
    echo "installed from $wheels: $(cd "$site" && ls | tr '\n' ' ')"
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 || true
} | tee "$out/gpu_check.log"
set +e
PYTHON=$python bash benchmarks/gpu_check.sh --out "$out/gpu_check.md" "$@" 2>&1 | tee -a "$out/gpu_check.log"
exit "${PIPESTATUS[0]}"
