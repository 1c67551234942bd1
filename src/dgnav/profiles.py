"""Run profiles: one switch sizing all work (smoke for CI, quick for a laptop, full), and every
number a profile sizes, here and nowhere else (docs/design.md 4.4).

The profile comes from the ``DGNAV_PROFILE`` environment variable (default "quick") unless
given explicitly; every notebook reads and writes under ``runs/<profile>/``. The stages read their
sizes from :func:`get_profile`: the benchmark build (``BenchmarkConfig.for_profile``), pretraining
(``stages/pretrain.py``, ``WaypointTrainConfig`` / ``ViewTrainConfig.for_profile``), Stage A and the
planner runs (``train/stage_a_data.py``, ``stages/training.py``), the notebooks' ablation
evaluations and survey, and ``dgnav notebooks`` (``notebook_runner.py``).

This module imports no torch and no model code (the environment side reads it too).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from dgnav.errors import ConfigError

PROFILES = ("smoke", "quick", "full")
ENV_VAR = "DGNAV_PROFILE"


@dataclass(frozen=True)
class BenchmarkSizes:
    """The :class:`~dgnav.data.benchmark.BenchmarkConfig` fields a profile sets (docs/design.md 3);
    path counts are per house. Its other fields keep their defaults in every profile."""

    train_scenes: int
    val_unseen_scenes: int  # unseen houses are the unit a result generalises over
    test_scenes: int
    r2r_train_paths: int
    r2r_val_seen_paths: int
    r2r_unseen_paths: int
    r2r_unseen_instructions_per_path: int  # val_unseen and test
    rxr_train_paths: int
    rxr_val_seen_paths: int
    rxr_unseen_paths: int


@dataclass(frozen=True)
class Profile:
    name: str
    benchmark: BenchmarkSizes
    survey_houses: int  # houses generated for the summary in notebook 01
    # pretraining (notebook 02, dgnav.stages.pretrain): (train, val_unseen) poses per house; the waypoint
    # predictor's are navigation-graph poses (one depth panorama and heatmap each), the view encoder's
    # panoramas of 12 views; and each model's epochs (``--epochs`` overrides them)
    waypoint_poses: tuple[int, int]
    view_poses: tuple[int, int]
    waypoint_epochs: int
    view_encoder_epochs: int
    # Stage A (dgnav.train.stage_a_data): teacher rollouts per train path, and the train and val_seen
    # paths recorded (None = all)
    rollouts_per_path: int
    max_paths: int | None
    val_paths: int | None
    # planner runs (dgnav.stages.training): epochs in place of the run config's (None = the run
    # config's), at most this many generated instructions per train path (None = the run config's
    # ``paraphrases``), and the training seeds of every trained model in notebooks 03, 05, 07 and 08
    # (tables give mean +- std over them)
    planner_epochs: int | None
    max_paraphrases: int | None
    training_seeds: tuple[int, ...]
    ablation_episodes: int | None  # episodes per ablation evaluation, notebooks 06-09 (None = the whole split)
    cell_timeout_s: int  # seconds per notebook cell under ``dgnav notebooks`` (``--cell-timeout`` overrides)

    def __post_init__(self):
        if self.name not in PROFILES:
            raise ConfigError(f"profile must be one of {PROFILES}, got {self.name!r}")

    def run_dir(self, root: str | Path = "runs") -> Path:
        path = Path(root) / self.name
        path.mkdir(parents=True, exist_ok=True)
        return path


_PROFILES = {
    "smoke": Profile(
        "smoke",
        BenchmarkSizes(train_scenes=2, val_unseen_scenes=1, test_scenes=1, r2r_train_paths=4, r2r_val_seen_paths=1,
                       r2r_unseen_paths=4, r2r_unseen_instructions_per_path=3, rxr_train_paths=2,
                       rxr_val_seen_paths=1, rxr_unseen_paths=2),
        survey_houses=4, waypoint_poses=(16, 8), view_poses=(4, 2), waypoint_epochs=2, view_encoder_epochs=1,
        rollouts_per_path=1, max_paths=None, val_paths=2, planner_epochs=1, max_paraphrases=None,
        training_seeds=(0,), ablation_episodes=4, cell_timeout_s=600),
    "quick": Profile(
        "quick",
        # 720 R2R train paths in 36 houses (12 x 60 read the instruction far less), 240 val_unseen
        # paths in 16 houses, RxR-CE val_unseen >= 150 episodes (some houses hold fewer)
        BenchmarkSizes(train_scenes=36, val_unseen_scenes=16, test_scenes=16, r2r_train_paths=20,
                       r2r_val_seen_paths=2, r2r_unseen_paths=15, r2r_unseen_instructions_per_path=1,
                       rxr_train_paths=8, rxr_val_seen_paths=1, rxr_unseen_paths=12),
        # waypoint poses: 36 train houses x 70 (~2.5k pairs, as many as the 12 x 200 it had before it
        # had more houses), 16 val_unseen houses x 13 (about the 4 x 50 of benchmark version 1:
        # validation only reports, it selects nothing)
        survey_houses=100, waypoint_poses=(70, 13), view_poses=(14, 3), waypoint_epochs=30, view_encoder_epochs=12,
        rollouts_per_path=2, max_paths=None, val_paths=None, planner_epochs=None, max_paraphrases=None,
        # one notebook cell may collect Stage A and train a planner (~45 min on 2 cores)
        training_seeds=(0,), ablation_episodes=None, cell_timeout_s=4 * 3600),
    "full": Profile(
        "full",
        # R2R-CE: 61 / 11 / 18 scenes, ~10.8k train, 778 val_seen, 1839 val_unseen episodes
        BenchmarkSizes(train_scenes=61, val_unseen_scenes=11, test_scenes=18, r2r_train_paths=59,
                       r2r_val_seen_paths=4, r2r_unseen_paths=56, r2r_unseen_instructions_per_path=3,
                       rxr_train_paths=30, rxr_val_seen_paths=2, rxr_unseen_paths=30),
        survey_houses=100, waypoint_poses=(300, 75), view_poses=(60, 15), waypoint_epochs=40, view_encoder_epochs=20,
        # at most 4 generated instructions per train path: its 3.6k paths x 20 would hold ~5 GB of word
        # features in memory (quick: 720 x 20, ~1 GB)
        rollouts_per_path=2, max_paths=None, val_paths=None, planner_epochs=None, max_paraphrases=4,
        training_seeds=(0, 1, 2), ablation_episodes=None, cell_timeout_s=48 * 3600),
}


def get_profile(name: str | None = None) -> Profile:
    """The named profile, or the one ``DGNAV_PROFILE`` selects (default "quick")."""
    if not name:
        name = os.environ.get(ENV_VAR, "quick")
        if name not in PROFILES:
            raise ConfigError(f"{ENV_VAR} must be one of {PROFILES}, got {name!r}")
    if name not in PROFILES:
        raise ConfigError(f"profile must be one of {PROFILES}, got {name!r}")
    return _PROFILES[name]
