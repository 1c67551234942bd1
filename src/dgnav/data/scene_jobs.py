"""Per-scene generation jobs shared by the dataset builders: run in parallel, save one npz.

A generated file records ``meta`` (split, generator config, benchmark config); a file whose
meta matches is reused, anything else is regenerated. Files are written atomically.
"""

from __future__ import annotations

import io
import json
import multiprocessing as mp
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from dgnav.errors import DatasetError
from dgnav.io import atomic_write_bytes


def scene_meta(bench_root: str | Path, split: str, config) -> str:
    """What a split's per-scene data depends on: the generator config and the sha256 of each of
    the split's scene files (not the episode counts: more paths in the same houses reuse it)."""
    manifest = Path(bench_root) / "manifest.json"
    if not manifest.exists():
        raise DatasetError(f"{bench_root}: no manifest.json (build the benchmark first)")
    m = json.loads(manifest.read_text())
    scenes = m["scenes"]["train" if split == "val_seen" else split]
    return json.dumps({"split": split, "config": asdict(config),
                       "scenes": {s: m["files"][f"scenes/{s}.json.gz"] for s in scenes}}, sort_keys=True)


def is_current(out_path: Path, meta: str) -> bool:
    if not out_path.exists():
        return False
    try:
        with np.load(out_path) as f:
            return str(f["meta"]) == meta
    except (OSError, KeyError, ValueError):
        return False


def pool_context():
    """The start method of the job processes: the platform's default (fork on Linux: no start-up cost,
    and a plain script needs no ``__main__`` guard), but spawn once this process holds a CUDA context
    (a model moved to a GPU): CUDA does not survive a fork, and its driver threads hold locks a forked
    child would copy. torch is never imported here (the environment side stays free of it): only a
    torch the caller already imported is asked."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.cuda.is_initialized():
        return mp.get_context("spawn")
    return None


def run_scene_jobs(fn: Callable, jobs: list, workers: int = 1, desc: str = "scenes", progress: bool = True) -> list:
    """``[fn(job) for job in jobs]``, in order, in ``workers`` processes when > 1 (:func:`pool_context`)."""
    results = []
    with tqdm(total=len(jobs), desc=desc, disable=not progress) as bar:
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers, mp_context=pool_context()) as pool:
                for res in pool.map(fn, jobs):
                    results.append(res)
                    bar.update()
        else:
            for job in jobs:
                results.append(fn(job))
                bar.update()
    return results


def save_npz(out_path: Path, arrays: dict[str, np.ndarray], meta: str) -> Path:
    buf = io.BytesIO()
    np.savez(buf, **arrays, meta=np.array(meta))
    atomic_write_bytes(out_path, buf.getvalue())
    return out_path


def load_npz(path: str | Path, keys, what: str) -> dict[str, np.ndarray]:
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: no {what} (generate them first)")
    try:
        with np.load(path) as f:
            return {k: f[k] for k in keys}
    except (OSError, KeyError, ValueError) as exc:
        raise DatasetError(f"{path}: not a {what} file ({exc})") from exc
