#!/usr/bin/env bash
# The GPU check on a machine without network, from the source tree: installs the wheels that
# benchmarks/offline_wheels.sh built (pybullet, scikit-fmm, gymnasium, farama-notifications) into a
# temporary folder, puts it and src/ on PYTHONPATH, and runs benchmarks/gpu_check.sh, its table to
# OUTDIR/gpu_check.md and its whole output to OUTDIR/gpu_check.log.
#
#   DGNAV_COMMIT=<commit> bash benchmarks/gpu_check_offline.sh WHEELS OUTDIR [gpu_check.py options]
#
# WHEELS and OUTDIR may be relative to the current folder. PYTHON is the interpreter that holds torch
# (default python3). DGNAV_COMMIT names the commit where the copy of the tree has no .git. Exit
# status: gpu_check's (1 if a part failed, 124 at its time limit); 3 if the wheels did not install
# or pybullet lacks numpy (the log says why).
set -euo pipefail
if [ $# -lt 2 ]; then
    sed -n 2,12p "$0" >&2
    exit 2
fi
mkdir -p "$2"
out=$(cd "$2" && pwd)
log=$out/gpu_check.log
wheels=$(cd "$1" 2>/dev/null && pwd) || wheels=$1
shift 2
cd "$(dirname "$0")/.."
python=${PYTHON:-python3}
site=$(mktemp -d)
trap 'rm -rf "$site"' EXIT
shopt -s nullglob
found=("$wheels"/*.whl)
if [ ${#found[@]} -eq 0 ]; then
    echo "no wheels in $wheels (benchmarks/offline_wheels.sh builds them)" | tee "$log" >&2
    exit 3
fi
if ! "$python" -m pip install -q --no-index --no-deps --no-compile --target "$site" "${found[@]}" >"$log" 2>&1; then
    echo "the wheels in $wheels did not install (pip's words above)" | tee -a "$log" >&2
    exit 3
fi
export PYTHONPATH="$site:$PWD/src${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
if ! "$python" -c "import pybullet, sys; sys.exit(0 if pybullet.isNumpyEnabled() else 1)" >>"$log" 2>&1; then
    echo "pybullet here has no numpy support (its renders ~6x slower): build it with benchmarks/offline_wheels.sh" |
        tee -a "$log" >&2
    exit 3
fi
{
    echo "installed from $wheels: $(cd "$site" && ls | tr '\n' ' ')"
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 || true
} | tee -a "$log"
set +e
PYTHON=$python bash benchmarks/gpu_check.sh --out "$out/gpu_check.md" "$@" 2>&1 | tee -a "$log"
exit "${PIPESTATUS[0]}"
