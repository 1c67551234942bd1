"""Planner inputs from numpy step records: one record per planning step, padded into a batch.

A :class:`StepRecord` is everything the planner sees at one step except the view features,
which belong to the episode (``views`` (V, 12, Dv): one panorama per visited node, in visiting
order). Token order: [STOP, visited 0 .. P-1, ghosts by id]; ``ghost_sources`` lists, per
ghost, the flattened indices node * 12 + view of the candidate views that produced it.
The agent side builds records (:mod:`dgnav.agent.graph_inputs`); this module only pads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dgnav.model.policy import NODE_GHOST, NODE_PAD, NODE_STOP, NODE_VISITED, POS_FEATURES, PlannerInputs

NUM_VIEWS = 12


@dataclass
class StepRecord:
    num_visited: int  # P: visited nodes 0 .. P-1 (their panoramas are views[:P])
    ghost_ids: list[int]
    ghost_sources: list[list[int]]  # per ghost, indices into the flattened P * 12 views
    pos_features: np.ndarray  # (1 + P + G, 7) float32
    dist_m: np.ndarray  # (1 + P + G, 1 + P + G) float32
    label: int = -1  # teacher's token index (0 = STOP), -1 if none

    @property
    def num_tokens(self) -> int:
        return 1 + self.num_visited + len(self.ghost_ids)

    def to_dict(self) -> dict:
        return {"num_visited": self.num_visited, "ghost_ids": list(self.ghost_ids),
                "ghost_sources": [list(s) for s in self.ghost_sources],
                "pos_features": self.pos_features.astype(np.float32), "dist_m": self.dist_m.astype(np.float32),
                "label": int(self.label)}


def collate(records: list[StepRecord], views: list[np.ndarray], words: list[np.ndarray],
            device: torch.device | str = "cpu") -> tuple[PlannerInputs, torch.Tensor]:
    """Pad B records (with their episodes' views (V_b, 12, Dv) and words (L_b, Dw)) into
    :class:`PlannerInputs` and labels (B,) over the padded token layout."""
    b = len(records)
    p = max(r.num_visited for r in records)
    g = max(max(len(r.ghost_ids) for r in records), 1)
    s = max([len(x) for r in records for x in r.ghost_sources] + [1])
    n = 1 + p + g
    length = max(len(w) for w in words)
    dv, dw = views[0].shape[-1], words[0].shape[-1]
    out_words = np.zeros((b, length, dw), np.float32)
    word_valid = np.zeros((b, length), bool)
    out_views = np.zeros((b, p, NUM_VIEWS, dv), np.float32)
    sources = np.zeros((b, g, s), np.int64)
    source_valid = np.zeros((b, g, s), bool)
    node_type = np.full((b, n), NODE_PAD, np.int64)
    pos = np.zeros((b, n, POS_FEATURES), np.float32)
    dist = np.zeros((b, n, n), np.float32)
    labels = np.full(b, -100, np.int64)  # -100: ignored by cross_entropy
    for i, (r, v, w) in enumerate(zip(records, views, words)):
        pv, gv = r.num_visited, len(r.ghost_ids)
        out_words[i, :len(w)] = w
        word_valid[i, :len(w)] = True
        out_views[i, :pv] = v[:pv]
        for j, src in enumerate(r.ghost_sources):
            sources[i, j, :len(src)] = src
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
        words=out_words, word_valid=word_valid, views=out_views, ghost_sources=sources,
        ghost_source_valid=source_valid, node_type=node_type, pos_features=pos, dist_m=dist).items()}
    return PlannerInputs(**t), torch.from_numpy(labels).to(device)


def token_to_action(record: StepRecord, padded_index: int, padded_visited: int) -> int | None:
    """Map a padded token index back to a ghost id (None for STOP)."""
    if padded_index == 0:
        return None
    j = padded_index - 1 - padded_visited
    if not 0 <= j < len(record.ghost_ids):
        raise ValueError(f"token {padded_index} is not a ghost of this record")
    return record.ghost_ids[j]
