"""Planner inputs from numpy step records: one record per planning step, padded into a batch.

A :class:`StepRecord` is everything the planner sees at one step except what belongs to the
whole episode: the view features (``views`` (V, 12, Dv), one panorama per visited node in
visiting order) and the instruction words. Token order: [STOP, visited 0 .. P-1, ghosts by
id]; ``ghost_sources`` lists, per ghost, the flattened indices node * 12 + view of the
candidate views that produced it.
The agent side builds records (:mod:`dgnav.agent.graph_inputs`); this module only pads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dgnav.model.planner_inputs import NODE_GHOST, NODE_PAD, NODE_STOP, NODE_VISITED, POS_FEATURES, PlannerInputs

NUM_VIEWS = 12


@dataclass
class StepRecord:
    num_visited: int  # P: visited nodes 0 .. P-1 (their panoramas are views[:P])
    ghost_ids: list[int]
    ghost_sources: list[list[int]]  # per ghost, indices into the flattened P * 12 views
    pos_features: np.ndarray  # (1 + P + G, 7) float32
    dist_m: np.ndarray  # (1 + P + G, 1 + P + G) float32
    label: int = -1  # teacher's token index (0 = STOP), -1 if none
    position_xy: tuple[float, float] | None = None  # the agent's position (world frame, m), recorded in Stage A
    heading_rad: float | None = None  # and its heading (world frame); None in collections made before it was kept

    @property
    def num_tokens(self) -> int:
        return 1 + self.num_visited + len(self.ghost_ids)

    @property
    def goes_back(self) -> bool:
        """The label is a ghost first seen from an earlier visited node than the current one
        (the last, P - 1, as reaching a ghost adds a node): the teacher returns to a frontier left
        at an earlier step. False for STOP, a visited node or a ghost the current node first saw."""
        g = self.label - 1 - self.num_visited
        return (0 <= g < len(self.ghost_ids) and bool(self.ghost_sources[g])
                and min(self.ghost_sources[g]) // NUM_VIEWS < self.num_visited - 1)

    def to_dict(self) -> dict:
        return {"num_visited": self.num_visited, "ghost_ids": list(self.ghost_ids),
                "ghost_sources": [list(s) for s in self.ghost_sources],
                "pos_features": self.pos_features.astype(np.float32), "dist_m": self.dist_m.astype(np.float32),
                "label": int(self.label)} | {k: v for k, v in (("position_xy", self.position_xy),
                                                                ("heading_rad", self.heading_rad)) if v is not None}

    @classmethod
    def from_dict(cls, d: dict) -> StepRecord:
        """The record :meth:`to_dict` wrote. Records written up to fa00987 may also hold ``start_pose``
        (for the removed ``PlannerConfig.start_frame``); it is ignored."""
        return cls(**{k: v for k, v in d.items() if k != "start_pose"})


def collate(records: list[StepRecord], views: list[np.ndarray], words: list[np.ndarray], groups=None,
            device: torch.device | str = "cpu", view_keys=None) -> tuple[PlannerInputs, torch.Tensor]:
    """Pad B records into :class:`PlannerInputs` and labels (B,) over the padded token layout.

    ``views[k]`` (V_k, 12, Dv) and ``words[k]`` (L_k, Dw) belong to group k (a rollout), and
    ``groups[i]`` names record i's group (default: record i is group i). Each group's panoramas
    and instruction are stored once, so the planner encodes them once for all its steps.
    Groups with the same ``view_keys[k]`` (default: each its own) hold prefixes of one panorama
    sequence (e.g. steps of one rollout with other instructions), stored once: the longest.
    """
    b = len(records)
    groups = list(range(b)) if groups is None else [int(k) for k in groups]
    p = max(r.num_visited for r in records)
    g = max(max(len(r.ghost_ids) for r in records), 1)
    s = max([len(x) for r in records for x in r.ghost_sources] + [1])
    n = 1 + p + g
    used = sorted(set(groups))  # groups present, renumbered 0 .. R-1 in this batch
    slot = {k: j for j, k in enumerate(used)}
    key = {k: k if view_keys is None else view_keys[k] for k in used}
    blocks = {}  # view key -> the longest panorama sequence of its groups
    for k in used:
        if key[k] not in blocks or len(views[k]) > len(blocks[key[k]]):
            blocks[key[k]] = views[k]
    starts = dict(zip(blocks, np.cumsum([0] + [len(v) for v in blocks.values()])))  # key -> first panorama
    offsets = [starts[key[k]] for k in used]  # each group's first panorama
    length = max(len(words[k]) for k in used)
    dw = words[used[0]].shape[-1]
    out_words = np.zeros((len(used), length, dw), np.float32)
    word_valid = np.zeros((len(used), length), bool)
    for j, k in enumerate(used):
        out_words[j, :len(words[k])] = words[k]
        word_valid[j, :len(words[k])] = True
    out_views = np.concatenate([np.asarray(v, np.float32) for v in blocks.values()])  # (U, 12, Dv)
    step_group = np.array([slot[k] for k in groups], np.int64)
    visited_index = np.zeros((b, p), np.int64)
    sources = np.zeros((b, g, s), np.int64)
    source_valid = np.zeros((b, g, s), bool)
    node_type = np.full((b, n), NODE_PAD, np.int64)
    pos = np.zeros((b, n, POS_FEATURES), np.float32)
    dist = np.zeros((b, n, n), np.float32)
    labels = np.full(b, -100, np.int64)  # -100: ignored by cross_entropy
    for i, r in enumerate(records):
        pv, gv = r.num_visited, len(r.ghost_ids)
        base = offsets[step_group[i]]
        visited_index[i, :pv] = base + np.arange(pv)
        for j, src in enumerate(r.ghost_sources):
            sources[i, j, :len(src)] = base * NUM_VIEWS + np.asarray(src, np.int64)
            source_valid[i, j, :len(src)] = True
        # padded layout: STOP, visited at 1 .. pv, ghosts at 1 + p .. 1 + p + gv
        index = np.concatenate([[0], 1 + np.arange(pv), 1 + p + np.arange(gv)])
        node_type[i, 0] = NODE_STOP
        node_type[i, 1:1 + pv] = NODE_VISITED
        node_type[i, 1 + p:1 + p + gv] = NODE_GHOST
        pos[i, index] = r.pos_features
        dist[i][np.ix_(index, index)] = r.dist_m
        if r.label >= 0:
            labels[i] = index[r.label]
    t = {k: torch.from_numpy(a).to(device) for k, a in dict(
        words=out_words, word_valid=word_valid, step_group=step_group, views=out_views, visited_index=visited_index,
        ghost_sources=sources, ghost_source_valid=source_valid, node_type=node_type, pos_features=pos,
        dist_m=dist).items()}
    return PlannerInputs(**t), torch.from_numpy(labels).to(device)


def token_to_action(record: StepRecord, padded_index: int, padded_visited: int) -> int | None:
    """Map a padded token index back to a ghost id (None for STOP)."""
    if padded_index == 0:
        return None
    j = padded_index - 1 - padded_visited
    if not 0 <= j < len(record.ghost_ids):
        raise ValueError(f"token {padded_index} is not a ghost of this record")
    return record.ghost_ids[j]
