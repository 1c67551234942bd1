#!/usr/bin/env bash
# The GPU check of issue 47 (benchmarks/gpu_check.py): planner update times CUDA vs CPU at the dgnav
# and paper sizes, a short Stage A run, evaluation throughput with lock-step, peak GPU memory; prints
# a markdown table for environment.md.
#
#   bash benchmarks/gpu_check.sh                          # one GPU, full size: at most 8 minutes
#   bash benchmarks/gpu_check.sh --device cpu --size tiny # what CI runs (tests/test_gpu_check.py)
#
# PYTHON picks the interpreter (default .venv/bin/python, which needs the CUDA build of torch on a GPU
# node: environment.md); GPU_CHECK_TIMEOUT_S the time limit (default 480 s).
set -euo pipefail
cd "$(dirname "$0")/.."
export CUBLAS_WORKSPACE_CONFIG="${CUBLAS_WORKSPACE_CONFIG:-:4096:8}"  # deterministic cuBLAS, as training asks
exec timeout "${GPU_CHECK_TIMEOUT_S:-480}" "${PYTHON:-.venv/bin/python}" benchmarks/gpu_check.py "$@"
