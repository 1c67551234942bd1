"""Execute the notebook sequence in order with nbconvert (the package's main job)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from dgnav.errors import DgnavError
from dgnav.profiles import ENV_VAR, get_profile


def run_notebooks(profile: str | None = None, notebooks_dir: str | Path = "notebooks",
                  runs_root: str | Path = "runs", cell_timeout_s: int | None = None,
                  only: list[str] | None = None) -> list[Path]:
    """Execute ``notebooks/NN_*.ipynb`` in order under ``profile``; return the executed copies.

    Each executed notebook is written to ``runs/<profile>/notebooks/``. The working directory
    of every notebook is the repository root, so relative paths like ``runs/`` agree.
    Raises :class:`DgnavError` naming the notebook and cell that failed.
    """
    import nbformat
    from nbconvert.preprocessors import CellExecutionError, ExecutePreprocessor

    prof = get_profile(profile)
    os.environ[ENV_VAR] = prof.name
    root = Path(notebooks_dir).resolve().parent
    out_dir = prof.run_dir(runs_root) / "notebooks"
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = sorted(Path(notebooks_dir).glob("[0-9][0-9]_*.ipynb"))
    if only:
        paths = [p for p in paths if any(p.name.startswith(o) for o in only)]
    if not paths:
        raise DgnavError(f"no notebooks NN_*.ipynb found in {notebooks_dir}")
    done = []
    for path in paths:
        start = time.perf_counter()
        print(f"[{prof.name}] executing {path.name} ...", flush=True)
        nb = nbformat.read(path, as_version=4)
        executor = ExecutePreprocessor(timeout=cell_timeout_s or prof.cell_timeout_s, kernel_name="python3")
        try:
            executor.preprocess(nb, {"metadata": {"path": str(root)}})
        except CellExecutionError as exc:
            failed = out_dir / path.name
            nbformat.write(nb, failed)
            raise DgnavError(f"notebook {path.name} failed (partial output in {failed}):\n{exc}") from exc
        target = out_dir / path.name
        tmp = target.with_suffix(".ipynb.tmp")
        nbformat.write(nb, tmp)
        os.replace(tmp, target)
        done.append(target)
        print(f"[{prof.name}] {path.name} done in {time.perf_counter() - start:.1f} s", flush=True)
    return done
