"""benchmarks/gpu_check.sh at its tiny size on the CPU: every part of the GPU check runs and the
table has its rows (the figures themselves are only meaningful at the full size on a GPU)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_gpu_check_runs_on_the_cpu_at_its_tiny_size(tmp_path):
    out = tmp_path / "table.md"
    done = subprocess.run(["bash", str(ROOT / "benchmarks" / "gpu_check.sh"), "--device", "cpu", "--size", "tiny",
                           "--out", str(out)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "GPU_CHECK_TIMEOUT_S": "280"})
    assert done.returncode == 0, done.stderr[-3000:]
    table = out.read_text().splitlines()
    assert table[0].startswith("GPU check, size tiny: no GPU") and table[2] == \
        "| part | setting | device | result | peak GPU memory |"
    rows = [line.split(" | ") for line in table[4:]]
    assert all(len(r) == 5 for r in rows) and done.stdout.strip().endswith(table[-1])
    parts = [r[0].lstrip("| ") for r in rows]
    assert [p.split(",")[0] for p in parts] == ["planner update"] * 2 + ["Stage A run", "Stage A epoch",
                                                                           "smoke benchmark"] + ["evaluation"] * 3 + \
        ["val_unseen evaluation"]
    assert "dgnav size" in parts[0] and "paper size (hidden 768" in parts[1]
    assert [r[1] for r in rows[5:8]] == ["2 episodes, 1 process x lock-step 1", "2 episodes, 1 process x lock-step 2",
                                         "2 episodes, 2 processes x lock-step 2"]
    assert all(r[2] == "cpu" or r[2].startswith("cpu fp32") for r in rows)
    assert all(r[3].endswith("episodes/s") for r in rows[5:8])
