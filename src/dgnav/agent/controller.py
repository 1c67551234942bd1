"""The low-level controller: turn the planner's choice of a ghost into VLN-CE actions.

Executing a ghost g chosen at visited node c (docs/design.md 2.1 step 7):

1. pick g's front f minimising path(c, f) + |f - g| (the planner's node-ghost distance);
2. walk the visited graph's shortest node path c -> f, then head for g's mean position;
3. toward each target, turn (15 deg) while the bearing is off by more than half a turn, else
   step forward (0.25 m), through :meth:`NavEnv.act` (no rendering);
4. on a blocked step, *tryout* (docs/design.md 2.5): pick a side at random and try six heading
   offsets (15 ... 90 deg) on it, one forward step each, then the six on the other side;
   the first step that moves ends the tryout and the walk re-aims at its target.

A target is passed within ``node_reach_m`` (intermediate nodes) or one forward step (the
last). The walk gives up when no tryout heading moves, when ``stall_actions`` actions have
brought the target no ``stall_gain_m`` closer (a ghost behind a wall would otherwise eat the
episode's step budget in tryouts), after ``max_actions_per_target`` moves toward one target,
or at the environment's step cap. Then one panorama is rendered
for the next decision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dgnav.errors import ConfigError
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim.conventions import wrap_angle
from dgnav.sim.env import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT, NavEnv


@dataclass(frozen=True)
class ControllerConfig:
    node_reach_m: float = 0.3
    tryout_offsets: int = 6
    max_actions_per_target: int = 120  # moves (a turn, a step or a whole tryout) toward one target
    stall_actions: int = 60  # give up when this many actions bring the target no 5 cm closer
    stall_gain_m: float = 0.05

    def __post_init__(self):
        if self.node_reach_m <= 0:
            raise ConfigError(f"ControllerConfig.node_reach_m must be positive, got {self.node_reach_m}")
        if self.tryout_offsets < 1 or self.max_actions_per_target < 1 or self.stall_actions < 1:
            raise ConfigError("ControllerConfig.tryout_offsets, max_actions_per_target and stall_actions "
                              "must be >= 1")


@dataclass
class MoveResult:
    reached: bool  # the last target was reached
    actions: int  # low-level actions taken (turns included)
    collisions: int  # blocked forward steps
    observation: dict | None = None  # the panorama rendered afterwards (render=True)


class Controller:
    """Drives a :class:`NavEnv` along targets; ``rng`` picks the tryout side."""

    def __init__(self, env: NavEnv, config: ControllerConfig | None = None, rng: np.random.Generator | None = None):
        self.env = env
        self.config = config or ControllerConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._turn_rad = math.radians(env.config.turn_angle_deg)

    # --- primitive moves ---------------------------------------------------------------

    def _act(self, action: int) -> bool:
        """One action; True if it was a forward step that moved."""
        before = self.env.position.copy()
        self.env.act(action)
        return action == MOVE_FORWARD and not np.array_equal(before, self.env.position)

    def _tryout(self) -> bool:
        side = 1 if self.rng.random() < 0.5 else -1
        offset = 0  # net turns taken, + = left
        for s in (side, -side):
            for k in range(1, self.config.tryout_offsets + 1):
                while offset != s * k:
                    if self.env.done:
                        return False
                    step = 1 if s * k > offset else -1
                    self._act(TURN_LEFT if step > 0 else TURN_RIGHT)
                    offset += step
                if self.env.done:
                    return False
                if self._act(MOVE_FORWARD):
                    return True
        return False

    def _walk_to(self, target, tol_m: float) -> bool:
        target = np.asarray(target, float)
        best_m, best_at = math.inf, self.env.steps
        for _ in range(self.config.max_actions_per_target):
            dist_m = float(np.linalg.norm(target - self.env.position))
            if dist_m <= tol_m:
                return True
            if dist_m < best_m - self.config.stall_gain_m:
                best_m, best_at = dist_m, self.env.steps
            if self.env.done or self.env.steps - best_at >= self.config.stall_actions:
                return False  # the step cap, or a stall (e.g. a ghost behind a wall)
            d = target - self.env.position
            diff = wrap_angle(math.atan2(d[1], d[0]) - self.env.heading_rad)
            if abs(diff) > self._turn_rad / 2:
                self._act(TURN_LEFT if diff > 0 else TURN_RIGHT)
            elif not self._act(MOVE_FORWARD) and not self._tryout():
                return False
        return bool(np.linalg.norm(target - self.env.position) <= tol_m)

    # --- public moves ------------------------------------------------------------------

    def go_to(self, targets, render: bool = True) -> MoveResult:
        """Visit targets (K, 2) in order; the last within one forward step."""
        pts = np.asarray(targets, float).reshape(-1, 2)
        steps0, coll0 = self.env.steps, self.env.collisions
        reached = True
        for k, p in enumerate(pts):
            last = k == len(pts) - 1
            tol = self.env.config.forward_step_m if last else self.config.node_reach_m
            if not self._walk_to(p, tol):
                reached = False
                break
        obs = self.env.observe() if render else None
        return MoveResult(reached, self.env.steps - steps0, self.env.collisions - coll0, obs)

    def best_front(self, graph: TopoGraph, current: int, ghost_id: int) -> int:
        """The ghost's front node f minimising path(current, f) + |f - ghost|."""
        ghost = graph.ghosts[ghost_id]
        d = graph.visited_distances()[current]
        pos = graph.visited_positions()
        cost = [d[f] + float(np.linalg.norm(pos[f] - ghost.position)) for f in ghost.fronts]
        return ghost.fronts[int(np.argmin(cost))]

    def execute_ghost(self, graph: TopoGraph, current: int, ghost_id: int, render: bool = True
                      ) -> tuple[int, MoveResult]:
        """Walk to a ghost via its best front; returns (the visited node the position reached links
        to, result). That node is the front when the ghost was reached; after a failed walk (stalled,
        blocked, step cap) it is the node of the route nearest to where the agent stopped, not a
        front it may never have got to. The ghost is not consumed."""
        front = self.best_front(graph, current, ghost_id)
        pos = graph.visited_positions()
        nodes = graph.shortest_node_path(current, front)
        route = [pos[n] for n in nodes[1:]] + [graph.ghosts[ghost_id].position]
        move = self.go_to(np.array(route), render=render)
        if move.reached:
            return front, move
        gaps_m = np.linalg.norm(pos[nodes] - self.env.position, axis=1)
        return nodes[int(np.argmin(gaps_m))], move

    def go_to_node_and_stop(self, graph: TopoGraph, current: int, node: int) -> bool:
        """Walk the visited graph to ``node`` and call STOP (docs/design.md 2.1 step 8).

        Returns whether STOP was called (False when the step cap ended the episode first)."""
        pos = graph.visited_positions()
        route = [pos[n] for n in graph.shortest_node_path(current, node)[1:]]
        if route:
            self.go_to(np.array(route), render=False)
        if self.env.done:
            return False
        self.env.act(STOP)
        return True
