"""Policies for the map agent that see the panoramas: the learned planner, the recording teacher
(offline training data) and the random-ghost baseline.

All keep the frozen view encoder's features of every visited node's panorama
(:class:`ViewMemory`), which is what the planner's panorama encoder consumes.
"""

from __future__ import annotations

import numpy as np
import torch

from dgnav.agent.graph_inputs import label_of, step_record
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.devices import OnDevice, module_device
from dgnav.errors import DgnavError
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.model.batch import StepRecord, collate, token_to_action
from dgnav.model.policy import DGNavPlanner
from dgnav.model.view_encoder import ViewEncoder


class ViewMemory:
    """View features (12, Dv) of each visited node, in visiting order."""

    needs_observation = True

    def __init__(self, view_encoder: ViewEncoder):
        self.view_encoder = view_encoder
        self.views: list[np.ndarray] = []

    def on_visit(self, graph: TopoGraph, node: int, observation) -> None:
        if node != len(self.views):
            raise DgnavError(f"ViewMemory: visited node {node} arrived out of order (have {len(self.views)})")
        if observation is None:
            raise DgnavError("ViewMemory needs the panorama of every visited node")
        self.views.append(self.view_encoder.encode(observation["rgb"], observation["depth"]).astype(np.float16))

    def stacked(self) -> np.ndarray:
        return np.stack(self.views)  # (V, 12, Dv)


class PlannerPolicy(ViewMemory):
    """The learned planner: greedy over STOP and ghosts; stop probability = softmax at STOP.

    :meth:`token_probs` gives the last decision's probabilities of STOP and each ghost, for the
    teacher shadow."""

    def __init__(self, planner: DGNavPlanner | OnDevice, view_encoder: ViewEncoder, words: np.ndarray,
                 sample: bool = False, rng: np.random.Generator | None = None, keep_maps: bool = False):
        """``planner``: on the CPU as it is, on any other device wrapped in :class:`OnDevice` (its
        outputs come back as CPU tensors; one wrapper shared by the policies of a batch)."""
        if not isinstance(planner, OnDevice) and module_device(planner).type != "cpu":
            raise DgnavError(f"PlannerPolicy: a planner on {module_device(planner)} must come wrapped in "
                             f"dgnav.devices.OnDevice (the policy reads its outputs as CPU arrays)")
        super().__init__(view_encoder)
        self._last: tuple | None = None  # (ghost ids, STOP probability, ghost probabilities) of the last decision
        self.planner = planner.eval()
        self.words = np.asarray(words, np.float32)
        self.sample = sample
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.keep_maps = keep_maps  # keep the last step's scores and fused edge bias (step_info)
        self._info: dict = {}
        self._cache: dict = {}  # this episode's encoded instruction and panoramas

    @torch.inference_mode()
    def scores(self, record: StepRecord) -> np.ndarray:
        inputs, _ = collate([record], [self.stacked()], [self.words])
        out = self.planner(inputs, return_maps=self.keep_maps, cache=self._cache)
        probs = torch.softmax(out["logits"][0], dim=-1).numpy()
        if self.keep_maps:  # the last layer's E over [visited..., ghosts...] (STOP left out)
            self._info = {"probs": probs.round(5).tolist(),
                          "edge_bias": out["maps"][-1]["E"][0, 1:, 1:].numpy().round(4).tolist()}
        return probs

    def step_info(self) -> dict:
        """The last decision's token probabilities and fused edge bias E (when ``keep_maps``)."""
        return dict(self._info)

    def decide(self, graph, current, position, heading_rad, observation=None):
        record = self._record(graph, current, position, heading_rad)
        return self._choose(record, self.scores(record))

    def _record(self, graph, current, position, heading_rad) -> StepRecord:
        return step_record(graph, current, position, heading_rad)

    def token_probs(self) -> dict:
        """The last decision's probabilities (4 significant digits): {"-1": STOP, "<ghost id>": that ghost}."""
        if self._last is None:
            return {}
        ids, stop_p, ghost_p = self._last
        return {"-1": float(f"{stop_p:.4g}"), **{str(g): float(f"{p:.4g}") for g, p in zip(ids, ghost_p)}}

    def _choose(self, record: StepRecord, probs: np.ndarray):
        ghost_p = probs[1 + record.num_visited:]  # tokens: STOP, visited..., ghosts...
        self._last = (list(record.ghost_ids), float(probs[0]), ghost_p)  # token_probs() formats it on demand
        k = int(self.rng.choice(len(probs), p=probs / probs.sum())) if self.sample else int(np.argmax(probs))
        return token_to_action(record, k, record.num_visited), float(probs[0])

    @staticmethod
    @torch.inference_mode()
    def decide_batch(policies: list[PlannerPolicy], requests) -> list:
        """``decide`` for several episodes at once (:func:`~dgnav.agent.map_agent.run_episodes`):
        one planner forward over all their steps, padded; each policy then chooses from its own
        tokens' probabilities, so the choice is the one ``decide`` makes (up to float rounding)."""
        planner = policies[0].planner
        if any(p.planner is not planner for p in policies):
            raise DgnavError("PlannerPolicy.decide_batch: the policies must share one planner")
        records = [p._record(r.graph, r.current, r.position, r.heading_rad) for p, r in zip(policies, requests)]
        inputs, _ = collate(records, [p.stacked() for p in policies], [p.words for p in policies])
        out = planner(inputs, return_maps=any(p.keep_maps for p in policies))
        probs = torch.softmax(out["logits"], dim=-1).numpy()  # (B, N_max), 0 at padding
        p_max = max(r.num_visited for r in records)  # the padded layout: STOP, visited 1..p_max, ghosts
        answers = []
        for i, (policy, record) in enumerate(zip(policies, records)):
            pv, gv = record.num_visited, len(record.ghost_ids)
            index = np.concatenate([[0], 1 + np.arange(pv), 1 + p_max + np.arange(gv)])  # this step's tokens
            mine = probs[i, index]
            if policy.keep_maps:
                policy._info = {"probs": mine.round(5).tolist(),
                                "edge_bias": out["maps"][-1]["E"][i][np.ix_(index[1:], index[1:])].numpy()
                                .round(4).tolist()}
            answers.append(policy._choose(record, mine))
        return answers


def labelled_record(teacher: GeodesicTeacher, graph: TopoGraph, current: int, position, heading_rad: float):
    """(teacher's choice, the step's record labelled with it)."""
    choice = teacher.choose(graph, position)
    record = step_record(graph, current, position, heading_rad)
    record.label = label_of(record, choice)
    record.position_xy = (float(position[0]), float(position[1]))
    record.heading_rad = float(heading_rad)
    return choice, record


class RecordingTeacher(ViewMemory):
    """The geodesic teacher that records every step with its label (Stage A data, docs/design.md 2.4b).

    With probability ``deviation_p`` the *executed* action is a random ghost instead of the
    teacher's choice (the label stays the teacher's), so off-path states appear in the data.
    """

    def __init__(self, teacher: GeodesicTeacher, view_encoder: ViewEncoder, deviation_p: float = 0.0,
                 rng: np.random.Generator | None = None):
        super().__init__(view_encoder)
        self.teacher = teacher
        self.deviation_p = deviation_p
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.records: list[StepRecord] = []

    def decide(self, graph, current, position, heading_rad, observation=None):
        choice, record = labelled_record(self.teacher, graph, current, position, heading_rad)
        self.records.append(record)
        executed = choice
        if graph.num_ghosts and self.rng.random() < self.deviation_p:
            executed = graph.ghost_ids()[int(self.rng.integers(graph.num_ghosts))]
        return executed, self.teacher.stop_score(position)


class RandomGhostPolicy:
    """Baseline: a uniformly random ghost each step; STOP with probability 1 / (ghosts + 1)."""

    def __init__(self, rng: np.random.Generator | None = None):
        self.rng = rng if rng is not None else np.random.default_rng(0)

    def decide(self, graph, current, position, heading_rad, observation=None):
        ids = graph.ghost_ids()
        k = int(self.rng.integers(len(ids) + 1))
        ghost = None if k == len(ids) else ids[k]
        return ghost, 1.0 / (len(ids) + 1)
