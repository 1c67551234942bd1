"""``dgnav`` commands of the environment side: houses, the benchmark and the teacher-driven map agent."""

from __future__ import annotations

import json
from pathlib import Path

from dgnav.cli.arguments import add_profile
from dgnav.errors import DgnavError
from dgnav.io import json_safe, write_json


def _cmd_house(args) -> None:
    from dgnav.sim.floorplan import generate_house
    from dgnav.sim.navgraph import build_navgraph
    from dgnav.sim.navmesh import NavMesh
    from dgnav.viz.topdown import save_house_png

    spec = generate_house(args.seed)
    navmesh = NavMesh.from_scene(spec)
    graph = build_navgraph(spec, navmesh)
    out = Path(args.out or f"house_{args.seed:06d}.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    save_house_png(spec, out, navgraph=graph, navmesh=navmesh if args.shade else None)
    if args.json:
        Path(args.json).write_text(spec.to_json())
    print(f"{spec.scene_id}: {spec.width_m} x {spec.depth_m} m, {len(spec.rooms)} rooms/corridor pieces, "
          f"{len(spec.doors)} doors, {len(spec.objects)} objects, nav graph {graph.num_nodes} nodes / "
          f"{len(graph.edges)} edges -> {out}")


def _cmd_survey(args) -> None:
    from dgnav.sim.survey import survey_houses

    survey = survey_houses(range(args.start, args.start + args.n))
    print(survey.format())
    if not survey.all_connected:
        raise DgnavError("some houses have more than one navigable component")


def _benchmark_dir(profile: str, out: str | None) -> Path:
    return Path(out) if out else Path("runs") / profile / "benchmark"


def _cmd_build_benchmark(args) -> None:
    from dgnav.data.benchmark import BenchmarkConfig, build_benchmark

    config = BenchmarkConfig.for_profile(args.profile, seed=args.seed)
    out = _benchmark_dir(args.profile, args.out)
    manifest = build_benchmark(config, out, workers=args.workers, force=args.force)
    counts = ", ".join(f"{k} {v}" for k, v in manifest["counts"].items())
    print(f"benchmark [{args.profile}, seed {args.seed}] in {out}: {counts}; {len(manifest['files'])} files "
          f"in manifest.json")


def _cmd_dataset_stats(args) -> None:
    from dgnav.data.stats import dataset_stats, format_stats

    print(format_stats(dataset_stats(_benchmark_dir(args.profile, args.root))))


def _cmd_teacher_agent(args) -> None:
    from dgnav.agent.teacher_eval import format_table, gamma_sweep, oracle_factory
    from dgnav.data.store import PLANNING_STEPS, Benchmark

    bench = Benchmark(_benchmark_dir(args.profile, args.root))
    if args.waypoints == "oracle":
        waypoints_for = oracle_factory(bench)
    else:
        from dgnav.mapping.waypoints import load_predictor

        predictor = load_predictor(args.waypoints)
        waypoints_for = lambda scene_id: predictor  # noqa: E731 (one predictor for every scene)
    steps = args.planning_steps or PLANNING_STEPS[args.dataset]
    stats, summaries = gamma_sweep(bench, waypoints_for, args.dataset, args.split, args.max_episodes, args.seed,
                                   steps)
    print(f"sigma calibrated on {args.dataset} val_seen ({stats.n} steps): median {stats.sigma_med:.3f} rad, "
          f"q{stats.max_quantile:g} {stats.sigma_max:.3f} rad")
    print(f"teacher agent, {args.waypoints} waypoints, {args.dataset} {args.split} "
          f"({next(iter(summaries.values()))['episodes']} paths, seed {args.seed}):")
    print(format_table(summaries))
    name = "oracle" if args.waypoints == "oracle" else "learned"
    out = Path("runs") / args.profile / "teacher_agent" / f"{args.dataset}_{args.split}_{name}.json"
    write_json(out, json_safe({"sigma_stats": json.loads(stats.to_json()), "summaries": summaries,
                               "seed": args.seed, "waypoints": args.waypoints}))
    print(f"-> {out}")



def add_commands(sub) -> None:
    """Register house, survey-houses, build-benchmark, dataset-stats and teacher-agent."""
    house = sub.add_parser("house", help="generate a house and draw it from above (PNG)")
    house.add_argument("--seed", type=int, default=0)
    house.add_argument("--out", help="PNG path (default house_<seed, 6 digits>.png, e.g. house_000007.png)")
    house.add_argument("--json", help="also write the SceneSpec JSON here")
    house.add_argument("--shade", action="store_true", help="shade non-navigable space")
    house.set_defaults(func=_cmd_house)

    survey = sub.add_parser("survey-houses", help="generate N consecutive seeds and summarise them")
    survey.add_argument("--n", type=int, default=100)
    survey.add_argument("--start", type=int, default=0)
    survey.set_defaults(func=_cmd_survey)

    bench = sub.add_parser("build-benchmark", help="generate houses, episodes and splits (VLN-CE format)")
    add_profile(bench)
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--out", help="output folder (default runs/<profile>/benchmark)")
    bench.add_argument("--workers", type=int, default=2, help="parallel scene builders (same output)")
    bench.add_argument("--force", action="store_true", help="rebuild even if the manifest matches")
    bench.set_defaults(func=_cmd_build_benchmark)

    stats = sub.add_parser("dataset-stats", help="per-split counts and distributions of a built benchmark")
    add_profile(stats)
    stats.add_argument("--root", help="benchmark folder (default runs/<profile>/benchmark)")
    stats.set_defaults(func=_cmd_dataset_stats)

    teach = sub.add_parser("teacher-agent", help="teacher-driven map agent per gamma strategy (Table IV shape)")
    add_profile(teach)
    teach.add_argument("--root", help="benchmark folder (default runs/<profile>/benchmark)")
    teach.add_argument("--dataset", choices=("R2R_CE", "RxR_CE"), default="R2R_CE")
    teach.add_argument("--split", default="val_unseen")
    teach.add_argument("--waypoints", default="oracle", help="'oracle' or a waypoint-predictor checkpoint")
    teach.add_argument("--max-episodes", type=int, default=None, help="paths to run (default all)")
    teach.add_argument("--planning-steps", type=int, default=None, help="default 15 (R2R) / 25 (RxR)")
    teach.add_argument("--seed", type=int, default=0)
    teach.set_defaults(func=_cmd_teacher_agent)
