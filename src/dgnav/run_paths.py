"""The run folder of one profile: where each stage reads and writes (docs/design.md 4.2).

Layout under ``runs/<profile>/`` (each stage names the one that produces its inputs)::

    benchmark/                      dgnav build-benchmark        (notebook 01)
    waypoints/predictor.pt          dgnav train-waypoints        (notebook 02)
    view_encoder/view_encoder.pt    dgnav train-view-encoder     (notebook 02)
    instructions/                   the MiniLM cache (filled on demand)
    rollouts/<dataset>/seed<k>/<split>/   Stage A teacher rollouts (dgnav train; dgnav.train.stage_a_data)
    planners/<name>/planner.pt      a trained planner            (dgnav train --config configs/<name>.yaml)
    planners/<name>/dagger/planner.pt   after DAgger; evaluate it as name "<name>/dagger"
    eval/<name>/<tag>/records.jsonl evaluations                  (dgnav eval)

Paths only: this module imports no torch and no model code, so every layer can use it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dgnav.errors import DgnavError


@dataclass(frozen=True)
class RunPaths:
    profile: str
    root: Path = Path("runs")

    @property
    def base(self) -> Path:
        return self.root / self.profile

    @property
    def benchmark(self) -> Path:
        return self._need(self.base / "benchmark" / "manifest.json", "dgnav build-benchmark").parent

    @property
    def predictor(self) -> Path:
        return self._need(self.base / "waypoints" / "predictor.pt", "dgnav train-waypoints (notebook 02)")

    @property
    def view_encoder(self) -> Path:
        return self._need(self.base / "view_encoder" / "view_encoder.pt", "dgnav train-view-encoder (notebook 02)")

    def rollouts(self, dataset: str, split: str, seed: int = 0) -> Path:
        return self.base / "rollouts" / dataset / f"seed{seed}" / split

    def planner_dir(self, name: str) -> Path:
        return self.base / "planners" / name

    def planner(self, name: str) -> Path:
        """``planners/<name>/planner.pt``; trained by the run config whose ``name`` is ``name`` (the
        notebooks' in ``configs/``, the probes' in ``experiments/configs/``), ``<name>_seed<k>`` by
        that config with ``--seed k``."""
        path = self.planner_dir(name) / "planner.pt"
        return path if path.exists() else self._need(path, _train_command(name))

    def eval_dir(self, name: str, tag: str) -> Path:
        return self.base / "eval" / name / tag

    @property
    def instruction_cache(self) -> Path:
        return self.base / "instructions"

    def _need(self, path: Path, producer: str) -> Path:
        if not path.exists():
            where = "" if path.is_absolute() else f" (a path relative to the working directory, {Path.cwd()})"
            raise DgnavError(f"{path} is missing: run `{producer} --profile {self.profile}` first{where}")
        return path


def _train_command(name: str) -> str:
    """The ``dgnav train`` command that makes planner ``name`` (``<config name>[_seed<k>]``)."""
    base, _, seed = name.rpartition("_seed")
    base, seed = (base, f" --seed {seed}") if base and seed.isdigit() else (name, "")
    config = next((f"{d}/{base}.yaml" for d in ("configs", "experiments/configs")
                   if Path(d, f"{base}.yaml").is_file()), f"<the run config named {base!r}>")
    return f"dgnav train --config {config}{seed}"
