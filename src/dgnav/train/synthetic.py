"""Synthetic Stage A rollouts: random planning steps shaped like recorded ones, with no simulator.

For timing the planner and checking devices where no benchmark has been built
(``benchmarks/gpu_check.py``, the device tests): each rollout walks ``steps`` planning steps,
visiting one more node a step (so step t sees t + 1 panoramas), each step with about ``ghosts``
ghosts from ``sources`` candidate views each, random position features and distances, and a
teacher label (a ghost, STOP at the last step); its instruction has ``words`` word pieces. The
default shape is the quick profile's recorded Stage A steps (13.1k steps in 1440 rollouts, about 9
a rollout) read by the ``dgnav`` planner (384-d MiniLM words, 256-d view features). Everything is
drawn from ``seed`` alone; the rollouts are :class:`~dgnav.train.step_samples.StepSamples` input.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dgnav.errors import ConfigError
from dgnav.model.batch import NUM_VIEWS, StepRecord
from dgnav.model.planner_inputs import POS_FEATURES


@dataclass(frozen=True)
class SyntheticShape:
    rollouts: int = 64
    steps: int = 9  # planning steps a rollout
    ghosts: int = 8  # mean ghosts a step (drawn from ghosts // 2 .. 3 * ghosts // 2)
    sources: int = 2  # candidate views per ghost
    words: int = 60  # word pieces of an instruction
    view_dim: int = 256
    text_dim: int = 384

    def __post_init__(self):
        if min(self.rollouts, self.steps, self.ghosts, self.sources, self.words, self.view_dim, self.text_dim) < 1:
            raise ConfigError(f"SyntheticShape needs every size >= 1, got {self}")


def synthetic_rollouts(shape: SyntheticShape | None = None, seed: int = 0) -> tuple[list[dict], dict]:
    """(rollouts, words_of): Stage A rollouts of ``shape`` (module doc) and each one's instruction
    text -> word features (L, text_dim) float32."""
    s = shape or SyntheticShape()
    rng = np.random.default_rng(seed)
    rollouts, words_of = [], {}
    for k in range(s.rollouts):
        records = []
        for t in range(s.steps):
            p = t + 1
            g = int(rng.integers(max(s.ghosts // 2, 1), 3 * s.ghosts // 2 + 1))
            n = 1 + p + g
            xy = rng.uniform(0.0, 10.0, (n, 2))
            dist = np.linalg.norm(xy[:, None] - xy[None], axis=-1).astype(np.float32)
            sources = [sorted(rng.choice(p * NUM_VIEWS, s.sources, replace=False).tolist()) for _ in range(g)]
            label = 0 if t == s.steps - 1 else 1 + p + int(rng.integers(g))
            records.append(StepRecord(p, list(range(g)), sources, rng.normal(size=(n, POS_FEATURES)).astype(np.float32),
                                      dist, label))
        text = f"synthetic instruction {k}"
        words_of[text] = rng.normal(size=(s.words, s.text_dim)).astype(np.float32)
        rollouts.append({"episode_id": f"synthetic_{k}", "instructions": [text], "records": records,
                         "views": rng.normal(size=(s.steps, NUM_VIEWS, s.view_dim)).astype(np.float32)})
    return rollouts, words_of
