"""Stage A's training samples: the recorded steps of teacher rollouts, batched by unit.

A sample is one recorded step (:mod:`dgnav.train.offline`) with its rollout's panoramas and
instruction words. :class:`StepSamples` batches the steps of whole *units* (a rollout, or a pack
of relabelled one-step rollouts, :func:`~dgnav.train.relabel_units.with_relabelled`), so each
panorama and instruction is encoded once per batch, and draws each rollout's instruction (and
mirroring) per epoch from the seed alone, so a resumed run sees what an uninterrupted one did.
Batches and their targets are made on the CPU and handed out on :attr:`StepSamples.device`
(:meth:`StepSamples.to`; the CPU by default).
"""

from __future__ import annotations

import numpy as np
import torch

from dgnav.data.augment import mirror_instruction
from dgnav.data.sub_instructions import current_sub_instruction
from dgnav.errors import ConfigError, DgnavError
from dgnav.model.batch import collate, mirror_record, mirror_views
from dgnav.model.path_matching import MATCH_OTHERS, MATCH_ROUTES


class StepSamples:
    """Flattened (rollout, step) samples with their rollouts' views and words.

    A rollout holds its path's ``instructions`` (:mod:`dgnav.train.offline`); ``alternatives``
    (a rollout's episode id -> more instructions for its path, :mod:`dgnav.data.augment`) add to
    them. A rollout reads its first instruction until :meth:`draw_instructions` gives each
    rollout one of its options per epoch. With ``mirror`` (``words_of`` then also holds each
    option's :func:`~dgnav.data.augment.mirror_instruction`), a draw can also reflect the rollout:
    its words, panoramas and bearings (:func:`~dgnav.model.batch.mirror_record`).

    ``sub_instructions`` (text -> (K, 3): each sub-instruction's word pieces [start, end) and
    ``at_m``) and a rollout's ``progress_m`` (per record, metres along the reference path, or None)
    give the sub-instruction pointer its targets (:meth:`pointer_targets`).

    Training batches hold ``units`` (lists of rollout indices; default: each rollout alone), e.g.
    a pack of relabelled one-step rollouts (:func:`~dgnav.train.relabel_units.with_relabelled`).

    :meth:`match_batch` pairs routes with candidate instructions for instruction-path matching
    (:mod:`dgnav.model.path_matching`; needs ``mirror``); :meth:`align_batch` gives whole routes
    for instruction-route alignment (:mod:`dgnav.model.route_alignment`)."""

    def __init__(self, rollouts: list[dict], words_of: dict[str, np.ndarray],
                 alternatives: dict[str, list[str]] | None = None, mirror: bool = False,
                 sub_instructions: dict[str, np.ndarray] | None = None, units: list[list[int]] | None = None):
        self.rollouts = rollouts
        self.units = [[i] for i in range(len(rollouts))] if units is None else units
        alternatives = alternatives or {}
        self.texts = [(*r["instructions"], *alternatives.get(r["episode_id"], ())) for r in rollouts]
        self.sub_instructions = sub_instructions or {}
        self.drawn = [0] * len(rollouts)  # each rollout's option this epoch
        self.options = [[words_of[t] for t in ts] for ts in self.texts]
        self.mirror_options = [[words_of[mirror_instruction(t)] for t in ts] for ts in self.texts] if mirror else None
        self.sided = [[mirror_instruction(t) != t for t in ts] for ts in self.texts] if mirror else None  # names a side
        self.words = [o[0] for o in self.options]
        self.mirrored = [False] * len(rollouts)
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

    def draw_instructions(self, seed: int, epoch: int, mirror_p: float = 0.0) -> None:
        """Each rollout takes one of its options, and is reflected with probability ``mirror_p``,
        drawn from (seed, epoch, rollout) alone, so a resumed run draws what an uninterrupted one did."""
        if mirror_p > 0 and self.mirror_options is None:
            raise ConfigError("mirror_p > 0 needs StepSamples built with mirror=True")
        for i, options in enumerate(self.options):
            rng = np.random.default_rng([seed, epoch, i])
            k = int(rng.integers(len(options))) if len(options) > 1 else 0
            self.mirrored[i] = bool(mirror_p > 0 and rng.random() < mirror_p)
            self.words[i] = (self.mirror_options if self.mirrored[i] else self.options)[i][k]
            self.drawn[i] = k

    def __len__(self) -> int:
        return len(self.index)

    def batch(self, idx):
        """Steps ``idx`` as one padded batch; each rollout's panoramas and words go in once."""
        pairs = [self.index[int(k)] for k in idx]
        records = [mirror_record(r) if self.mirrored[i] else r
                   for i, r in ((i, self.rollouts[i]["records"][j]) for i, j in pairs)]
        views = {i: mirror_views(self.rollouts[i]["views"]) if self.mirrored[i] else self.rollouts[i]["views"]
                 for i, _ in pairs}
        words = {i: self.words[i] for i, _ in pairs}
        # a relabelled step's panoramas are a prefix of its source rollout's: stored once per batch
        keys = {i: (self.rollouts[i].get("views_of", i), self.mirrored[i]) for i in views}
        return collate(records, views, words, groups=[i for i, _ in pairs], device=self.device, view_keys=keys)

    def match_batch(self, idx, others: int = MATCH_OTHERS, max_routes: int = MATCH_ROUTES):
        """Routes and candidate instructions for instruction-path matching
        (:mod:`dgnav.model.path_matching`): the last of the steps ``idx`` of each of their first
        ``max_routes`` rollouts (in ``idx`` order), each repeated for C = 2 + ``others`` candidates:
        its own words, its own with "left" and "right" swapped, and the words of the next ``others``
        of these rollouts (cyclically). A candidate is invalid where the swap changes nothing, where
        there are too few rollouts, or where the other rollout follows the same path. Returns
        (inputs of R * C steps, route-major, and valid (R, C) bool)."""
        if self.mirror_options is None:
            raise ConfigError("instruction-path matching needs StepSamples built with mirror=True")
        last = {}  # rollout -> its last step among idx, in idx order
        for k in idx:
            i, j = self.index[int(k)]
            last[i] = max(last.get(i, -1), j)
        routes = list(last)[:max_routes]
        path = [self.path_of(i) for i in routes]
        c = 2 + others
        records, views, words, keys, groups = [], {}, {}, {}, []
        valid = np.zeros((len(routes), c), bool)
        for a, i in enumerate(routes):
            rec = self.rollouts[i]["records"][last[i]]
            rec = mirror_record(rec) if self.mirrored[i] else rec
            pano = mirror_views(self.rollouts[i]["views"]) if self.mirrored[i] else self.rollouts[i]["views"]
            swapped = (self.options if self.mirrored[i] else self.mirror_options)[i][self.drawn[i]]
            other = [(a + s) % len(routes) for s in range(1, others + 1)]
            candidates = [self.words[i], swapped, *(self.words[routes[b]] for b in other)]
            valid[a] = [True, self.sided[i][self.drawn[i]],
                        *(s < len(routes) and path[b] != path[a] for s, b in zip(range(1, others + 1), other))]
            for n, w in enumerate(candidates):  # group a * C + n: route a with candidate n
                views[a * c + n], words[a * c + n] = pano, w
                keys[a * c + n] = (self.rollouts[i].get("views_of", i), self.mirrored[i])
                records.append(rec)
                groups.append(a * c + n)
        inputs, _ = collate(records, views, words, groups=groups, device=self.device, view_keys=keys)
        return inputs, torch.from_numpy(valid).to(self.device)

    def path_of(self, i) -> str:
        """The path rollout ``i`` follows (its trajectory id; else its episode id)."""
        r = self.rollouts[int(i)]
        return r.get("trajectory_id", r["episode_id"])

    def route_rollouts(self) -> list[int]:
        """The rollouts that walk a whole route: all but the relabelled one-step ones."""
        return [i for i, r in enumerate(self.rollouts) if "views_of" not in r]

    def align_batch(self, rollout_ids):
        """For instruction-route alignment (:mod:`dgnav.model.route_alignment`): the last step of
        each rollout (distinct), in that order, as :meth:`batch`'s inputs, and same_path (R, R) bool:
        which rollouts follow one path."""
        inputs, _ = self.batch([self.steps_of[int(i)][-1] for i in rollout_ids])
        path = np.array([self.path_of(i) for i in rollout_ids])
        return inputs, torch.from_numpy(path[:, None] == path[None, :]).to(self.device)

    def pointer_targets(self, idx) -> torch.Tensor:
        """(B, 2) long: the word pieces [start, end) of the sub-instruction each step should follow
        (:func:`~dgnav.data.sub_instructions.current_sub_instruction`); (-1, -1) where the drawn
        instruction's sub-instructions are unknown (the benchmark's own), the rollout is mirrored
        (its words shift) or the agent's position was not recorded."""
        out = torch.full((len(idx), 2), -1, dtype=torch.long)
        for row, k in enumerate(idx):
            i, j = self.index[int(k)]
            subs = self.sub_instructions.get(self.texts[i][self.drawn[i]])
            progress = self.rollouts[i].get("progress_m")
            if subs is None or self.mirrored[i] or progress is None or progress[j] is None:
                continue
            span = subs[current_sub_instruction(subs[:, 2], progress[j]), :2]
            if span[0] >= 0:
                out[row] = torch.as_tensor(span.astype(np.int64))
        return out.to(self.device)

    def goes_back(self, idx) -> torch.Tensor:
        """(B,) bool: the steps ``idx`` whose label returns to a ghost an earlier node saw first
        (:attr:`~dgnav.model.batch.StepRecord.goes_back`)."""
        return torch.tensor([self.rollouts[i]["records"][j].goes_back for i, j in (self.index[int(k)] for k in idx)],
                            dtype=torch.bool).to(self.device)

    def ghost_goal_m(self, idx) -> list:
        """Per step ``idx``, its ghosts' geodesic distances to the goal (G,), or None where the
        rollout has none (:func:`~dgnav.train.goal_distances.attach_goal_distances`)."""
        out = []
        for k in idx:
            i, j = self.index[int(k)]
            d = self.rollouts[i].get("ghost_goal_m")
            out.append(None if d is None else d[j])
        return out

    def goal_offsets(self, idx) -> torch.Tensor:
        """(B, 2) float: the goal in each step's agent frame (m; x ahead, y left), reflected with a
        mirrored rollout; NaN where the rollout has none
        (:func:`~dgnav.train.goal_distances.attach_goal_offsets`)."""
        out = torch.full((len(idx), 2), float("nan"))
        for row, k in enumerate(idx):
            i, j = self.index[int(k)]
            g = self.rollouts[i].get("goal_offset_m")
            if g is not None and g[j] is not None:
                out[row] = torch.as_tensor(g[j]) * torch.tensor([1.0, -1.0 if self.mirrored[i] else 1.0])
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
