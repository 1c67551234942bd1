"""Instruction augmentation: new instructions for a recorded path, from the benchmark's own generator.

Each episode's reference path is analysed again (:func:`~dgnav.data.path_facts.analyse_path`,
in the scene it was generated in) and :func:`~dgnav.data.instructions.generate_instruction`
writes ``k`` more instructions for it: the same facts (doors, turns, rooms, where to stop),
other phrasings, other landmarks, other sentence joins. The planner is then trained on a
random one of them per rollout and epoch, so it cannot tell paths apart by the wording of
their three instructions and has to read what they say. Only train episodes are augmented
(never a split that is evaluated).

The paraphrases depend only on the benchmark, the episode and ``seed``.
"""

from __future__ import annotations

import zlib

import numpy as np

from dgnav.data.episode import Episode
from dgnav.data.instructions import GeneratedInstruction, generate_instruction
from dgnav.data.path_facts import analyse_path
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError

STYLE = {"R2R_CE": "r2r", "RxR_CE": "rxr"}


def paraphrases(bench: Benchmark, dataset: str, episodes: list[Episode], k: int, seed: int = 0) -> dict[str, list[str]]:
    """episode id -> ``k`` generated instructions for its reference path (the episode's own not included)."""
    return {eid: [g.text for g in gs] for eid, gs in generated_paraphrases(bench, dataset, episodes, k, seed).items()}


def generated_paraphrases(bench: Benchmark, dataset: str, episodes: list[Episode], k: int,
                          seed: int = 0) -> dict[str, list[GeneratedInstruction]]:
    """As :func:`paraphrases`, with each instruction's facts and sub-instructions."""
    if dataset not in STYLE:
        raise ConfigError(f"paraphrases: unknown dataset {dataset!r}; choose from {sorted(STYLE)}")
    if k < 0:
        raise ConfigError(f"paraphrases: k must be >= 0, got {k}")
    out = {}
    for e in episodes:
        facts = analyse_path(bench.scene(e.scene_id), e.reference_path_xy, e.start_heading_rad)
        rng = np.random.default_rng([seed, zlib.crc32(str(e.episode_id).encode())])
        out[str(e.episode_id)] = [generate_instruction(facts, rng, STYLE[dataset]) for _ in range(k)]
    return out
