"""Ground-truth actions: a follower that walks a reference path with VLN-CE's action space.

Discrete actions only (MOVE_FORWARD 0.25 m, TURN_LEFT / TURN_RIGHT 15 deg, STOP), with the same
no-sliding rule as :class:`dgnav.sim.env.NavEnv`: a blocked forward step does not move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dgnav.sim.conventions import wrap_angle
from dgnav.sim.env import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from dgnav.sim.navmesh import NavMesh


@dataclass(frozen=True)
class FollowResult:
    positions: np.ndarray  # (A + 1, 2): the start, then the position after each action
    actions: tuple[int, ...]  # ends with STOP when reached
    reached: bool
    final_error_m: float


def follow_path(navmesh: NavMesh, start_xy, start_heading_rad: float, waypoints, forward_m: float = 0.25,
                turn_deg: float = 15.0, max_steps: int = 500, reach_m: float = 0.3) -> FollowResult:
    """Walk to each waypoint in turn: turn when the bearing is off by more than half a turn
    increment, else step forward; a waypoint counts as passed within ``reach_m`` (the last one
    within one step, then STOP).

    A blocked step triggers a tryout (docs/design.md 2.5): turn one increment at a time, alternating
    sides with growing offsets, and try a step at each, up to six headings; then turn back
    towards the waypoint. If no heading works, or when ``max_steps`` actions (its STOP included)
    would be exceeded, the follower gives up: ``reached=False`` wherever it stands, and never
    more than ``max_steps`` actions.
    """
    path = np.asarray(waypoints, float).reshape(-1, 2)
    pos = np.asarray(start_xy, float).copy()
    heading = float(start_heading_rad)
    turn = math.radians(turn_deg)
    positions, actions = [pos.copy()], []

    def act(a) -> bool:
        nonlocal pos, heading
        actions.append(a)
        moved = False
        if a == MOVE_FORWARD:
            nxt = pos + forward_m * np.array([math.cos(heading), math.sin(heading)])
            moved = navmesh.segment_navigable(pos, nxt)
            if moved:
                pos = nxt
        elif a in (TURN_LEFT, TURN_RIGHT):
            heading = wrap_angle(heading + (turn if a == TURN_LEFT else -turn))
        positions.append(pos.copy())
        return moved

    def out_of_steps() -> bool:  # one action is kept for the STOP
        return len(actions) >= max_steps - 1

    def tryout() -> bool:
        offset = 0  # net turns taken, in increments (+ = left)
        for k in range(1, 7):
            want = (k + 1) // 2 * (1 if k % 2 else -1)  # +1, -1, +2, -2, +3, -3
            while offset != want and not out_of_steps():
                act(TURN_LEFT if want > offset else TURN_RIGHT)
                offset += 1 if want > offset else -1
            if out_of_steps():
                return False
            if act(MOVE_FORWARD):
                return True
        return False

    last = len(path) - 1
    gave_up = False
    for k in range(1, len(path)):
        tol = forward_m if k == last else reach_m
        while np.linalg.norm(path[k] - pos) > tol and not gave_up:
            diff = wrap_angle(math.atan2(path[k][1] - pos[1], path[k][0] - pos[0]) - heading)
            if out_of_steps():
                gave_up = True
            elif abs(diff) > turn / 2:
                act(TURN_LEFT if diff > 0 else TURN_RIGHT)
            elif not act(MOVE_FORWARD) and not tryout():
                gave_up = True
        if gave_up:
            break
    error = float(np.linalg.norm(path[-1] - pos))
    reached = not gave_up and error <= forward_m
    if reached:
        act(STOP)
    return FollowResult(np.stack(positions), tuple(actions), reached, error)
