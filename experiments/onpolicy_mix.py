"""DAgger-style rollouts of a trained planner on every quick train path, in Stage A's format.

    python experiments/onpolicy_mix.py NAME BETA OUT_DIR [PER_PATH]

At each decision the teacher's choice is executed with probability BETA and the planner's greedy
choice otherwise (``DAggerPolicy``); every step is labelled with the teacher's choice. Each
rollout is driven by one of its path's instructions, drawn at random, and keeps them all, as a
Stage A rollout does. Shards of 40 paths (``shard_00000.pt`` ...), written atomically; a killed
run resumes at the first missing shard. ``experiments/train_agg.py`` trains on them.
"""
import io
import multiprocessing as mp
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

SHARD_PATHS = 40


def collect_shard(args):
    name, beta, ids, k, per_path = args
    torch.set_num_threads(1)
    from dgnav.agent.map_agent import MapAgentConfig, run_episodes
    from dgnav.agent.policies import PlannerPolicy
    from dgnav.agent.teacher import make_teacher
    from dgnav.data.episode import episodes_by_path
    from dgnav.data.store import Benchmark
    from dgnav.mapping.adaptive import GammaConfig
    from dgnav.mapping.waypoints import load_predictor
    from dgnav.model.policy import load_planner
    from dgnav.model.view_encoder import load_view_encoder
    from dgnav.run_paths import RunPaths
    from dgnav.sim.env import NavEnv
    from dgnav.train.run_models import words_lookup
    from dgnav.train.stage_b import DAggerPolicy

    paths = RunPaths("quick")
    bench = Benchmark(paths.benchmark)
    by_path = episodes_by_path(bench.episodes("R2R_CE", "train"))
    predictor, encoder = load_predictor(paths.predictor), load_view_encoder(paths.view_encoder)
    planner = load_planner(paths.planner(name))
    words_of = words_lookup(paths, planner.config.text_layer)
    groups = [by_path[t] for t in ids]
    envs = [NavEnv(bench.scenes(sorted({g[0].scene_id for g in groups}))) for _ in range(2)]
    jobs, meta = [], []
    for j, group in enumerate(groups):
        for r in range(per_path):
            rng = np.random.default_rng([7, k, j, r])
            e = group[int(rng.integers(len(group)))]  # the instruction that drives this rollout
            teacher = make_teacher("spl", bench.navmesh(e.scene_id), e)
            policy = DAggerPolicy(planner, encoder, words_of([e.instruction.instruction_text])[0], teacher, beta, rng)
            jobs.append({"episode": e, "waypoints": predictor, "policy": policy, "rng": rng})
            meta.append((group, e, r))
    try:
        recs = run_episodes(envs, jobs, PlannerPolicy.decide_batch,
                            MapAgentConfig(max_planning_steps=15, gamma=GammaConfig(gamma_fix=0.5)))
    finally:
        for env in envs:
            env.close()
    rollouts = []
    for (group, e, r), job, rec in zip(meta, jobs, recs):
        rollouts.append({"episode_id": str(group[0].episode_id), "trajectory_id": str(group[0].trajectory_id),
                         "rollout": 100 + r, "driven_by": str(e.episode_id), "sr": rec.metrics["SR"],
                         "episode_ids": [str(x.episode_id) for x in group],
                         "instructions": [x.instruction.instruction_text for x in group],
                         "views": job["policy"].stacked(), "records": [x.to_dict() for x in job["policy"].records]})
    buf = io.BytesIO()
    torch.save({"config": {"planner": name, "beta": beta, "per_path": per_path}, "rollouts": rollouts}, buf)
    return k, buf.getvalue()


def main():
    from dgnav.data.episode import episodes_by_path
    from dgnav.data.store import Benchmark
    from dgnav.io import atomic_write_bytes
    from dgnav.run_paths import RunPaths

    name, beta, out = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3])
    per_path = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    out.mkdir(parents=True, exist_ok=True)
    ids = list(episodes_by_path(Benchmark(RunPaths("quick").benchmark).episodes("R2R_CE", "train")))
    shards = [ids[i:i + SHARD_PATHS] for i in range(0, len(ids), SHARD_PATHS)]
    todo = [(name, beta, s, k, per_path) for k, s in enumerate(shards) if not (out / f"shard_{k:05d}.pt").exists()]
    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        for k, data in pool.map(collect_shard, todo):
            atomic_write_bytes(out / f"shard_{k:05d}.pt", data)
            rs = torch.load(io.BytesIO(data), weights_only=False)["rollouts"]
            print(f"shard {k}: {len(rs)} rollouts, train SR {100 * np.mean([r['sr'] for r in rs]):.1f} %, "
                  f"{sum(len(r['records']) for r in rs)} steps", flush=True)


if __name__ == "__main__":
    main()
