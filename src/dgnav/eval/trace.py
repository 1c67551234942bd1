"""Single episodes for the qualitative figures (Figs. 8 and 9): which to show, and re-running one.

:func:`trace_episode` runs an episode exactly as :func:`~dgnav.eval.evaluate.evaluate` ran it
(the same subset index, hence the same seed) but keeps per-step graph snapshots and the
planner's probabilities and fused edge bias. The pickers choose an episode from evaluation
records by a stated criterion, so a figure says why it shows what it shows.
"""

from __future__ import annotations

import numpy as np

from dgnav.agent.map_agent import MapAgentConfig, run_episode
from dgnav.data.store import Benchmark
from dgnav.errors import DatasetError
from dgnav.eval.evaluate import EvalConfig, Models, episode_policy, episode_subset
from dgnav.sim.env import NavEnv


def trace_episode(bench_root, config: EvalConfig, models: Models, episode_id: str, snapshot_steps: int = 3) -> dict:
    """One episode of ``config``'s split run as :func:`evaluate` runs it (the same seed), with
    the graph kept after each of the first ``snapshot_steps`` steps and, for the planner, its
    token probabilities and fused edge bias (for Figs. 8 and 9). Nothing is written."""
    bench = Benchmark(bench_root)
    episodes = episode_subset(bench.episodes(config.dataset, config.split), config.max_episodes)
    index = {str(e.episode_id): k for k, e in enumerate(episodes)}
    if str(episode_id) not in index:
        raise DatasetError(f"{bench.split_path(config.dataset, config.split)}: no episode {episode_id!r}")
    k = index[str(episode_id)]
    episode = episodes[k]
    rng = np.random.default_rng([config.seed, k])
    words = models.words_of([episode.instruction.instruction_text])[0] if config.policy == "planner" else None
    policy = episode_policy(config, models, bench, episode, words, rng, keep_maps=True)
    agent = MapAgentConfig(max_planning_steps=config.planning_steps, gamma=config.gamma,
                           snapshot_steps=snapshot_steps, keep_snapshot=True)
    env = NavEnv(bench.scenes([episode.scene_id]))
    try:
        rec = run_episode(env, episode, models.waypoints_for(episode.scene_id), policy, agent, rng,
                          reference_xy=bench.gt_locations(config.dataset, config.split).get(str(episode.episode_id)))
    finally:
        env.close()
    return {**rec.to_dict(), "instruction": episode.instruction.instruction_text,
            "reference_path": [list(p) for p in episode.reference_path_xy]}


def contrasting_episode(records_a: list[dict], records_b: list[dict]) -> str:
    """An episode both runs hold where b succeeds and a fails (the one with the largest NE gap),
    else the one where b's NE is most below a's (for qualitative figures)."""
    a = {r["episode_id"]: r["metrics"] for r in records_a}
    common = [r for r in records_b if r["episode_id"] in a]
    if not common:
        raise DatasetError("contrasting_episode: the two runs share no episode")

    def gap(r):
        m = a[r["episode_id"]]
        return (r["metrics"]["SR"] - m["SR"], m["NE"] - r["metrics"]["NE"])

    return max(common, key=gap)["episode_id"]


def dispersed_starts(records: list[dict]) -> list[str]:
    """Episode ids by their first planning step's sigma_t, largest first (finite sigmas only): where
    a dynamic gamma departs most from a fixed one at the start."""
    finite = [r for r in records if r["sigmas"] and np.isfinite(r["sigmas"][0])]
    if not finite:
        raise DatasetError("dispersed_starts: no record has a finite first sigma_t")
    return [r["episode_id"] for r in sorted(finite, key=lambda r: -r["sigmas"][0])]


def maps_differ(a: dict, b: dict, steps: int = 3) -> bool:
    """Whether two traces of one episode built different maps within their first ``steps``
    snapshots: another number of visited nodes or ghosts, or ghosts elsewhere (by 1 cm)."""
    for sa, sb in zip(a["step_snapshots"][:steps], b["step_snapshots"][:steps]):
        ga, gb = ([g["position"] for g in s["ghosts"]] for s in (sa, sb))
        if len(sa["visited"]) != len(sb["visited"]) or len(ga) != len(gb):
            return True
        if len(ga) and np.abs(np.asarray(ga, float) - np.asarray(gb, float)).max() > 0.01:
            return True
    return len(a["step_snapshots"][:steps]) != len(b["step_snapshots"][:steps])
