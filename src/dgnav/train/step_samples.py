"""Stage A's training samples: the recorded steps of teacher rollouts, batched by unit.

A sample is one recorded step (:mod:`dgnav.train.offline`) with its rollout's panoramas and
instruction words. :class:`StepSamples` batches the steps of whole *units* (a rollout, or a pack
of relabelled one-step rollouts, :func:`~dgnav.train.relabel_units.with_relabelled`), so each
panorama and instruction is encoded once per batch, and draws each rollout's instruction per
epoch from the seed alone, so a resumed run sees what an uninterrupted one did.
Batches and their targets are made on the CPU and handed out on :attr:`StepSamples.device`
(:meth:`StepSamples.to`; the CPU by default).
"""

from __future__ import annotations

import numpy as np
import torch

from dgnav.data.sub_instructions import current_sub_instruction
from dgnav.errors import DgnavError
from dgnav.model.batch import collate


class StepSamples:
    """Flattened (rollout, step) samples with their rollouts' views and words.

    A rollout holds its path's ``instructions`` (:mod:`dgnav.train.offline`); ``alternatives``
    (a rollout's episode id -> more instructions for its path, :mod:`dgnav.data.augment`) add to
    them. A rollout reads its first instruction until :meth:`draw_instructions` gives each
    rollout one of its options per epoch.

    ``sub_instructions`` (text -> (K, 3): each sub-instruction's word pieces [start, end) and
    ``at_m``) and a rollout's ``progress_m`` (per record, metres along the reference path, or None)
    give the sub-instruction pointer its targets (:meth:`pointer_targets`).

    Training batches hold ``units`` (lists of rollout indices; default: each rollout alone), e.g.
    a pack of relabelled one-step rollouts (:func:`~dgnav.train.relabel_units.with_relabelled`)."""

    def __init__(self, rollouts: list[dict], words_of: dict[str, np.ndarray],
                 alternatives: dict[str, list[str]] | None = None,
                 sub_instructions: dict[str, np.ndarray] | None = None, units: list[list[int]] | None = None):
        self.rollouts = rollouts
        self.units = [[i] for i in range(len(rollouts))] if units is None else units
        alternatives = alternatives or {}
        self.texts = [(*r["instructions"], *alternatives.get(r["episode_id"], ())) for r in rollouts]
        self.sub_instructions = sub_instructions or {}
        self.drawn = [0] * len(rollouts)  # each rollout's option this epoch
        self.options = [[words_of[t] for t in ts] for ts in self.texts]
        self.words = [o[0] for o in self.options]
        self.index = [(i, j) for i, r in enumerate(rollouts) for j in range(len(r["records"]))
                      if r["records"][j].label >= 0]
        if not self.index:
            raise DgnavError("no labelled steps in the rollouts")
        self.steps_of = [[] for _ in rollouts]  # rollout -> its positions in self.index
        for k, (i, _) in enumerate(self.index):
            self.steps_of[i].append(k)
        self.device = torch.device("cpu")

    def to(self, device) -> StepSamples:
        """Hand out batches and targets on ``device`` from now on (the samples stay on the CPU); returns self."""
        self.device = torch.device(device)
        return self

    def draw_instructions(self, seed: int, epoch: int) -> None:
        """Each rollout takes one of its options, drawn from (seed, epoch, rollout) alone, so a
        resumed run draws what an uninterrupted one did."""
        for i, options in enumerate(self.options):
            rng = np.random.default_rng([seed, epoch, i])
            k = int(rng.integers(len(options))) if len(options) > 1 else 0
            self.words[i] = options[k]
            self.drawn[i] = k

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, idx):
        """Steps ``idx`` as one padded batch; each rollout's panoramas and words go in once."""
        pairs = [self.index[int(k)] for k in idx]
        records = [self.rollouts[i]["records"][j] for i, j in pairs]
        views = {i: self.rollouts[i]["views"] for i, _ in pairs}
        words = {i: self.words[i] for i, _ in pairs}
        # a relabelled step's panoramas are a prefix of its source rollout's: stored once per batch
        keys = {i: self.rollouts[i].get("views_of", i) for i in views}
        return collate(records, views, words, groups=[i for i, _ in pairs], device=self.device, view_keys=keys)

    def pointer_targets(self, idx) -> torch.Tensor:
        """(B, 2) long: the word pieces [start, end) of the sub-instruction each step should follow
        (:func:`~dgnav.data.sub_instructions.current_sub_instruction`); (-1, -1) where the drawn
        instruction's sub-instructions are unknown (the benchmark's own) or the agent's position
        was not recorded."""
        out = torch.full((len(idx), 2), -1, dtype=torch.long)
        for row, k in enumerate(idx):
            i, j = self.index[int(k)]
            subs = self.sub_instructions.get(self.texts[i][self.drawn[i]])
            progress = self.rollouts[i].get("progress_m")
            if subs is None or progress is None or progress[j] is None:
                continue
            span = subs[current_sub_instruction(subs[:, 2], progress[j]), :2]
            if span[0] >= 0:
                out[row] = torch.as_tensor(span.astype(np.int64))
        return out.to(self.device)

    def rollout_steps(self, rollout_ids) -> list[int]:
        return [k for i in rollout_ids for k in self.steps_of[int(i)]]

    def unit_steps(self, unit_ids) -> list[int]:
        return self.rollout_steps([i for u in unit_ids for i in self.units[int(u)]])

    def rollout_batch(self, rollout_ids):
        """All steps of some rollouts, as :meth:`batch` (their panoramas are encoded once)."""
        return self.batch(self.rollout_steps(rollout_ids))

    def describe_units(self, unit_ids) -> str:
        return self.describe(self.unit_steps(unit_ids))

    def describe(self, idx) -> str:
        ids = sorted({self.rollouts[self.index[int(k)][0]]["episode_id"] for k in idx})
        return f"episodes {', '.join(ids[:8])}{' ...' if len(ids) > 8 else ''}"
