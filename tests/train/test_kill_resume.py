"""A real training process killed with SIGKILL mid-run resumes from its checkpointed epoch to bit-identical
losses and weights."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from dgnav.checkpoint import load_checkpoint
from dgnav.data.scene_jobs import save_npz
from dgnav.mapping.waypoints import WaypointPredictorConfig
from dgnav.train.waypoints import WaypointTrainConfig, train_waypoint_predictor
from tests.train.test_waypoint_training import count_updates

SCRIPT = """
import sys, torch
torch.set_num_threads(1)
from dgnav.mapping.waypoints import WaypointPredictorConfig
from dgnav.train.waypoints import WaypointTrainConfig, train_waypoint_predictor
cfg = WaypointTrainConfig(epochs=6, batch_size=4, model=WaypointPredictorConfig(hidden=16, heads=2, input_px=8,
                                                                                layers=1))
train_waypoint_predictor(sys.argv[1], sys.argv[1], sys.argv[2], cfg, progress=False)
"""


def synthetic_pairs(path, n=96):
    rng = np.random.default_rng(0)
    targets = np.full((n, 24, 2), np.nan, np.float32)
    targets[:, 0] = rng.uniform([0, 0], [119, 11], (n, 2))
    save_npz(path, {"depth": rng.uniform(0.2, 8, (n, 12, 8, 8)).astype(np.float16),
                    "heatmap": rng.uniform(0, 10, (n, 120, 12)).astype(np.float16), "targets": targets,
                    "pose": np.zeros((n, 3), np.float32), "scene": np.zeros(n, np.int16),
                    "scene_ids": np.array(["synthetic"])}, "synthetic")
    return path


@pytest.mark.slow
def test_sigkill_mid_run_then_resume_is_bit_identical(tmp_path, monkeypatch):
    pairs = synthetic_pairs(tmp_path / "pairs.npz")
    killed, straight = tmp_path / "killed", tmp_path / "straight"
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(pairs), str(killed)], env=env)
    deadline = time.time() + 120
    while time.time() < deadline:  # wait for the second epoch's checkpoint, then kill mid-epoch 3
        last = killed / "last.pt"
        if last.exists() and load_checkpoint(last)["step"] >= 2:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    step = load_checkpoint(killed / "last.pt")["step"]
    assert 2 <= step < 6, "the process should have been killed mid-run"
    assert not (killed / "predictor.pt").exists()

    torch.set_num_threads(1)
    cfg = WaypointTrainConfig(epochs=6, batch_size=4, model=WaypointPredictorConfig(hidden=16, heads=2, input_px=8,
                                                                                    layers=1))
    counts = count_updates(monkeypatch)
    resumed = train_waypoint_predictor(pairs, pairs, killed, cfg, progress=False)
    # the resumed process started at the checkpointed epoch: it trained only the epochs left (96 pairs,
    # 24 batches an epoch), where a run that ignored last.pt would train all 6 to the same weights
    assert counts == {"updates": (6 - step) * 24, "epochs": 6 - step}
    # every epoch logged once: the killed run's, then the resumed run's (which logs the checkpointed
    # epoch itself when the kill came between last.pt and its log line)
    assert [json.loads(x)["step"] for x in (killed / "metrics.jsonl").read_text().splitlines()] == list(range(1, 7))
    subprocess.run([sys.executable, "-c", SCRIPT, str(pairs), str(straight)], env=env, check=True)
    uninterrupted = load_checkpoint(straight / "predictor.pt")
    assert [r["train_loss"] for r in resumed["epochs"]] == [r["train_loss"] for r in uninterrupted["history"]["epochs"]]
    a, b = load_checkpoint(killed / "predictor.pt")["model"], uninterrupted["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
