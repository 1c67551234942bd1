"""The teacher-driven map agent on a benchmark split: sanity check and upper bound (issue 4).

The geodesic teacher chooses among the ghosts the map offers, so its score measures the map
(waypoints + merge threshold gamma) and the controller, not language grounding. Table IV's
gamma strategies are compared on one split:

* fixed 0.25 / 0.40 / 0.50, random U[0.25, 0.50];
* dynamic (conditional_linear) with sigma_med / sigma_max calibrated on val_seen rollouts of the same
  agent at fixed gamma 0.5 (the paper calibrates on its converged baseline; with a teacher the
  sigma distribution reflects the waypoint source, which is what sigma measures).

Every strategy sees the same episodes and per-episode seeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from tqdm.auto import tqdm

from dgnav.agent.map_agent import EpisodeRecord, MapAgentConfig, run_episode, summarise
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.data.episode import episodes_by_path
from dgnav.data.store import Benchmark
from dgnav.mapping.adaptive import SigmaStats, calibrate, table_iv_configs
from dgnav.mapping.heatmap import OracleWaypoints
from dgnav.sim.env import EnvConfig, NavEnv


def unique_paths(episodes) -> list:
    """One episode per trajectory_id (R2R paths carry several instructions; the teacher ignores them)."""
    return [group[0] for group in episodes_by_path(episodes).values()]


def oracle_factory(bench: Benchmark) -> Callable[[str], OracleWaypoints]:
    return lambda scene_id: OracleWaypoints(bench.navmesh(scene_id), bench.navgraph(scene_id))


def run_teacher(bench: Benchmark, episodes, waypoints_for: Callable[[str], object], config: MapAgentConfig,
                dataset: str, split: str, seed: int = 0, env_config: EnvConfig | None = None,
                progress: bool = True, desc: str = "teacher") -> list[EpisodeRecord]:
    """Run the teacher-driven agent on ``episodes`` (of ``dataset``/``split``)."""
    env = NavEnv(bench.scenes(sorted({e.scene_id for e in episodes})), env_config)
    gt = bench.gt_locations(dataset, split)
    sources: dict[str, object] = {}
    records = []
    try:
        for k, e in enumerate(tqdm(episodes, desc=desc, disable=not progress, leave=False)):
            if e.scene_id not in sources:
                sources[e.scene_id] = waypoints_for(e.scene_id)
            teacher = GeodesicTeacher(bench.navmesh(e.scene_id), e.goal_xy)
            rng = np.random.default_rng([seed, k])
            records.append(run_episode(env, e, sources[e.scene_id], teacher, config, rng,
                                       reference_xy=gt.get(str(e.episode_id))))
    finally:
        env.close()
    return records


def gamma_sweep(bench: Benchmark, waypoints_for, dataset: str = "R2R_CE", split: str = "val_unseen",
                max_episodes: int | None = None, seed: int = 0, max_planning_steps: int = 15,
                progress: bool = True) -> tuple[SigmaStats, dict[str, dict]]:
    """Calibrate sigma on val_seen, then summarise every Table IV strategy on ``split``."""
    base = MapAgentConfig(max_planning_steps=max_planning_steps)
    seen = unique_paths(bench.episodes(dataset, "val_seen"))
    calib = run_teacher(bench, seen, waypoints_for, base, dataset, "val_seen", seed, progress=progress,
                        desc="calibrate sigma (val_seen, fixed 0.5)")
    stats = calibrate([s for r in calib for s in r.sigmas if math.isfinite(s)])
    episodes = unique_paths(bench.episodes(dataset, split))[:max_episodes]
    summaries = {}
    for name, gamma in table_iv_configs(stats).items():
        cfg = MapAgentConfig(max_planning_steps=max_planning_steps, gamma=gamma)
        records = run_teacher(bench, episodes, waypoints_for, cfg, dataset, split, seed, progress=progress,
                              desc=f"{split} {name}")
        summaries[name] = summarise(records)
    return stats, summaries


def format_table(summaries: dict[str, dict]) -> str:
    cols = ("TL", "NE", "OSR", "SR", "SPL", "nDTW", "N_node", "steps", "gamma_mean")
    lines = [f"{'strategy':<20}" + "".join(f"{c:>11}" for c in cols)]
    for name, s in summaries.items():
        lines.append(f"{name:<20}" + "".join(f"{s[c]:>11.2f}" for c in cols))
    return "\n".join(lines)
