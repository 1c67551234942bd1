"""The per-episode loop of a topological-map agent (docs/design.md 2.1).

Per planning step t, at visited node c:

1. waypoint candidates (relative angles, distances) from a *waypoint source* (the learned
   predictor or :class:`~dgnav.mapping.heatmap.OracleWaypoints`);
2. sigma_t = angular_dispersion(angles) and gamma_t = gamma_from_sigma(sigma_t) (eqs. 1-3);
3. ``TopoGraph.update`` with threshold gamma_t; each candidate's source is (c, the view it
   lies in), so a ghost knows which view tokens produced it;
4. the *policy* decides: ``policy.decide(graph, c, position, heading, observation)`` returns
   ``(ghost_id or None for STOP, stop_prob)``; the stop probability is stored on c;
5. a ghost is executed by the :class:`~dgnav.agent.controller.Controller` and consumed: the
   position reached becomes a new visited node linked to the front the agent left from (after a
   failed walk, to the route node nearest to where it stopped).

A policy may define ``on_visit(graph, node, observation)`` (called for every new visited node,
e.g. to encode its panorama) and ``needs_observation`` (render a panorama after every move).

:func:`episode_loop` is the loop as a generator that yields each step's :class:`Decision`;
:func:`run_episodes` steps several of them in lock-step over several environments, answering
a round's decisions with one batched call (the planner's forward over the whole batch), and
:func:`run_episode` is the one-environment case.

On STOP, at the last planning step (as in ETPNav), or when no ghost is left, the agent walks
to the visited node with the highest stored stop probability and stops there (docs/design.md 2.1
step 8). If the
low-level step cap ends the episode first, STOP was never called (the episode fails).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from dgnav.agent.controller import Controller, ControllerConfig
from dgnav.errors import ConfigError
from dgnav.eval.metrics import SUCCESS_DISTANCE_M, episode_metrics, vlnce_metrics
from dgnav.mapping.adaptive import GammaConfig, angular_dispersion, gamma_from_sigma
from dgnav.mapping.heatmap import polar_to_xy
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim import conventions
from dgnav.sim.env import NavEnv


@dataclass(frozen=True)
class MapAgentConfig:
    max_planning_steps: int = 15  # R2R; RxR uses 25
    gamma: GammaConfig = field(default_factory=GammaConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    keep_snapshot: bool = False  # store the final graph in the record (for figures)
    snapshot_steps: int = 0  # store the graph after each of the first k steps' update (for figures)

    def __post_init__(self):
        if self.max_planning_steps < 1:
            raise ConfigError(f"MapAgentConfig.max_planning_steps must be >= 1, got {self.max_planning_steps}")


@dataclass
class EpisodeRecord:
    episode_id: str
    trajectory_id: str  # the path: episodes of one path are one cluster in the statistics
    scene_id: str
    metrics: dict  # TL, NE, OSR, SR, SPL, nDTW, SDTW
    num_nodes: int  # N_node: visited + ghosts at the end
    num_visited: int
    num_ghosts: int
    steps: int  # low-level actions
    collisions: int
    planning_steps: int
    called_stop: bool  # STOP was called (False only when the step cap came first); the policy's or forced: end_reason
    end_reason: str  # "stop", "budget", "no_ghost", "step_cap"
    sigmas: list[float]  # per planning step
    gammas: list[float]
    node_counts: list[int]  # N_node after each step's update
    actions: list[int]  # chosen ghost id per step, -1 for STOP
    stop_probs: list[float]
    trajectory: list[list[float]]
    snapshot: dict | None = None
    step_snapshots: list = field(default_factory=list)  # graph, pose, gamma (+ the policy's step_info)
    vlnce_metrics: dict = field(default_factory=dict)  # metrics under VLN-CE's keys (distance_to_goal, success, ...)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Decision:
    """What the policy is asked at a planning step (its ``decide`` arguments)."""

    graph: TopoGraph
    current: int
    position: np.ndarray
    heading_rad: float
    observation: dict | None


def run_episode(env: NavEnv, episode, waypoints, policy, config: MapAgentConfig | None = None,
                rng: np.random.Generator | None = None, reference_xy=None) -> EpisodeRecord:
    """Run one episode (an :class:`~dgnav.data.episode.Episode`) and measure it.

    ``reference_xy``: the dense ground-truth path for nDTW (see :func:`episode_metrics`)."""
    job = {"episode": episode, "waypoints": waypoints, "policy": policy, "rng": rng, "reference_xy": reference_xy}
    return run_episodes([env], [job], config=config)[0]


def run_episodes(envs: list[NavEnv], jobs, decide_batch=None, config: MapAgentConfig | None = None,
                 on_record=None) -> list[EpisodeRecord]:
    """Run episodes in lock-step over several environments: at every round each running episode
    asks for its decision and ``decide_batch(policies, requests)`` answers all of them at once
    (e.g. :meth:`~dgnav.agent.policies.PlannerPolicy.decide_batch`: one planner forward for the
    whole batch). A finished episode's environment takes the next job.

    ``jobs`` (any iterable, read as environments free up): dicts with ``episode``, ``waypoints``,
    ``policy`` (one per episode: it keeps that episode's memory) and optionally ``rng`` and
    ``reference_xy``. ``on_record(i, record)`` is called as job i finishes. Returns the records in
    job order; each is the record :func:`run_episode` gives for the same job when the policy
    decides the same way one at a time (the default ``decide_batch`` calls each ``decide``)."""
    decide_batch = decide_batch or _decide_each
    records: dict[int, EpisodeRecord] = {}
    pending = enumerate(jobs)
    running: dict[int, tuple] = {}  # env slot -> (job index, job, its loop, its request)

    def start(slot: int) -> None:
        i, job = next(pending, (None, None))
        if job is not None:
            loop = episode_loop(envs[slot], job["episode"], job["waypoints"], job["policy"], config, job.get("rng"),
                                job.get("reference_xy"))
            running[slot] = (i, job, loop, next(loop))

    for slot in range(len(envs)):
        start(slot)
    while running:
        slots = sorted(running)
        answers = decide_batch([running[k][1]["policy"] for k in slots], [running[k][3] for k in slots])
        for slot, answer in zip(slots, answers):
            i, job, loop, _ = running.pop(slot)
            try:
                running[slot] = (i, job, loop, loop.send(answer))
            except StopIteration as done:
                records[i] = done.value
                if on_record is not None:
                    on_record(i, done.value)
                start(slot)
    return [records[i] for i in sorted(records)]


def _decide_each(policies, requests) -> list:
    return [p.decide(r.graph, r.current, r.position, r.heading_rad, r.observation) for p, r in zip(policies, requests)]


def episode_loop(env: NavEnv, episode, waypoints, policy, config: MapAgentConfig | None = None,
                 rng: np.random.Generator | None = None, reference_xy=None):
    """The episode as a generator: it yields a :class:`Decision` at every planning step, is sent
    back ``(ghost id or None for STOP, stop probability)``, and returns the :class:`EpisodeRecord`.
    The policy is used here only for its hooks (``on_visit``, ``needs_observation``, ``step_info``)."""
    cfg = config or MapAgentConfig()
    rng = rng if rng is not None else np.random.default_rng(0)
    controller = Controller(env, cfg.controller, rng)
    needs_obs = bool(getattr(waypoints, "needs_observation", False) or getattr(policy, "needs_observation", False))
    on_visit = getattr(policy, "on_visit", None)
    obs = env.begin(episode)
    graph = TopoGraph()
    current = graph.add_visited(env.position)
    if on_visit:
        on_visit(graph, current, obs)
    sigmas, gammas, node_counts, actions, stop_probs, step_snapshots = [], [], [], [], [], []
    end_reason, called_stop, t = "budget", False, 0
    for t in range(1, cfg.max_planning_steps + 1):
        angles, dists = waypoints.candidates(env.position, env.heading_rad, observation=obs)
        sigma = angular_dispersion(angles, cfg.gamma.dispersion_mode)
        gamma = gamma_from_sigma(sigma, cfg.gamma, rng)
        sigmas.append(sigma)
        gammas.append(gamma)
        views = [candidate_view(a) for a in angles]
        graph.update(current, polar_to_xy(env.position, env.heading_rad, angles, dists), gamma,
                     sources=[(current, k) for k in views])
        node_counts.append(graph.num_nodes)
        ghost, stop_prob = yield Decision(graph, current, env.position.copy(), env.heading_rad, obs)
        graph.set_stop_prob(current, stop_prob)
        actions.append(-1 if ghost is None else int(ghost))
        stop_probs.append(float(stop_prob))
        if t <= cfg.snapshot_steps:
            info = policy.step_info() if hasattr(policy, "step_info") else {}
            step_snapshots.append({**graph.snapshot(), "step": t, "position": [float(v) for v in env.position],
                                   "heading_rad": float(env.heading_rad), "sigma": float(sigma), "gamma": gamma,
                                   "current": int(current), "action": actions[-1], **info})
        if ghost is None:
            end_reason = "stop" if graph.num_ghosts else "no_ghost"
            break
        if t == cfg.max_planning_steps:  # the last step scores the current node, then stops
            break
        link, move = controller.execute_ghost(graph, current, ghost, render=needs_obs)
        obs = move.observation
        current = graph.consume_ghost(ghost, env.position, came_from=link)
        if on_visit:
            on_visit(graph, current, obs)
        if env.done:
            end_reason = "step_cap"
            break
    if end_reason != "step_cap":
        called_stop = controller.go_to_node_and_stop(graph, current, int(np.argmax(graph.stop_probs)))
        if not called_stop:  # the cap ran out on the walk to the stop node (docs/design.md 2.1 step 8)
            end_reason = "step_cap"
    nav, trajectory = env.navmesh(), np.array(env.trajectory)
    goal = np.asarray(episode.goal_xy, float)
    near_goal = trajectory[np.linalg.norm(trajectory - goal, axis=1) <= SUCCESS_DISTANCE_M]
    nav.prepare_field(goal, np.concatenate([trajectory[-1:], near_goal]))  # where NE and OSR ask
    metrics = episode_metrics(trajectory, called_stop, episode, nav.geodesic_distance, reference_xy=reference_xy)
    return EpisodeRecord(
        episode_id=str(episode.episode_id), trajectory_id=str(episode.trajectory_id), scene_id=episode.scene_id,
        metrics=metrics,
        num_nodes=graph.num_nodes, num_visited=graph.num_visited, num_ghosts=graph.num_ghosts,
        steps=env.steps, collisions=env.collisions, planning_steps=t, called_stop=called_stop,
        end_reason=end_reason, sigmas=[float(s) for s in sigmas], gammas=gammas, node_counts=node_counts,
        actions=actions, stop_probs=stop_probs,
        trajectory=np.round(np.array(env.trajectory), 4).tolist(),
        snapshot=graph.snapshot() if cfg.keep_snapshot else None, step_snapshots=step_snapshots,
        vlnce_metrics=vlnce_metrics(metrics))


def candidate_view(angle_rad: float) -> int:
    """The panorama view (0..11) whose 30-degree sector contains a relative angle."""
    return int(round(angle_rad / conventions.VIEW_SPACING_RAD)) % conventions.NUM_VIEWS


SUMMARY_KEYS = ("TL", "NE", "OSR", "SR", "SPL", "nDTW", "SDTW")


def summarise(records: list[EpisodeRecord]) -> dict[str, float]:
    """Means over episodes (success rates in %, as papers report them), N_node, steps."""
    if not records:
        return {}
    out = {}
    for k in SUMMARY_KEYS:
        v = float(np.mean([r.metrics[k] for r in records]))
        out[k] = 100 * v if k in ("OSR", "SR", "SPL", "nDTW", "SDTW") else v
    out["N_node"] = float(np.mean([r.num_nodes for r in records]))
    out["steps"] = float(np.mean([r.steps for r in records]))
    out["collisions"] = float(np.mean([r.collisions for r in records]))
    sig = [s for r in records for s in r.sigmas if math.isfinite(s)]
    out["sigma_mean"] = float(np.mean(sig)) if sig else math.nan
    out["gamma_mean"] = float(np.mean([g for r in records for g in r.gammas]))
    out["episodes"] = len(records)
    return out
