import json
import math
import subprocess
import sys
from dataclasses import dataclass

import pytest

from dgnav.data.scene_jobs import pool_context, run_scene_jobs, scene_meta
from dgnav.errors import DatasetError


@dataclass(frozen=True)
class Gen:
    poses_per_scene: int = 4


def write_manifest(root, r2r_train_paths=20, house_a="aaa"):
    root.mkdir(exist_ok=True)
    (root / "manifest.json").write_text(json.dumps({
        "config": {"r2r_train_paths": r2r_train_paths},
        "scenes": {"train": ["house_a"], "val_unseen": ["house_b"]},
        "files": {"scenes/house_a.json.gz": house_a, "scenes/house_b.json.gz": "bbb",
                  "R2R_CE/train/train.json.gz": f"episodes{r2r_train_paths}"}}))
    return root


def test_per_scene_data_depends_on_the_houses_not_on_the_episode_counts(tmp_path):
    before = scene_meta(write_manifest(tmp_path / "a"), "train", Gen())
    assert scene_meta(write_manifest(tmp_path / "b", r2r_train_paths=60), "train", Gen()) == before
    assert scene_meta(write_manifest(tmp_path / "c", house_a="changed"), "train", Gen()) != before
    assert scene_meta(tmp_path / "a", "val_seen", Gen()) != before  # the same houses, another split
    assert scene_meta(tmp_path / "a", "train", Gen(poses_per_scene=8)) != before
    assert json.loads(scene_meta(tmp_path / "a", "val_unseen", Gen()))["scenes"] == {"house_b": "bbb"}
    with pytest.raises(DatasetError, match="no manifest.json"):
        scene_meta(tmp_path / "missing", "train", Gen())


def test_job_processes_are_spawned_once_this_process_holds_a_cuda_context(monkeypatch):
    import torch

    import dgnav.data.scene_jobs as scene_jobs

    contexts = []
    real_pool = scene_jobs.ProcessPoolExecutor

    def pool(*args, mp_context=None, **kwargs):  # the real pool, its start method noted
        contexts.append(mp_context.get_start_method() if mp_context else None)
        return real_pool(*args, mp_context=mp_context, **kwargs)

    monkeypatch.setattr(scene_jobs, "ProcessPoolExecutor", pool)
    assert pool_context() is None  # no CUDA here: the platform's default (fork on Linux)
    assert run_scene_jobs(math.sqrt, [4.0, 9.0], workers=2, progress=False) == [2.0, 3.0]
    monkeypatch.setattr(torch.cuda, "is_initialized", lambda: True)  # as after a model moved to a GPU
    assert pool_context().get_start_method() == "spawn"
    assert run_scene_jobs(math.sqrt, [4.0, 9.0, 16.0], workers=2, progress=False) == [2.0, 3.0, 4.0]
    assert contexts == [None, "spawn"]


def test_the_environment_side_asks_torch_only_if_the_caller_imported_it():
    code = "import sys; from dgnav.data.scene_jobs import pool_context; assert pool_context() is None; " \
           "assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
