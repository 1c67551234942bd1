"""The ``dgnav`` command."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dgnav.errors import DgnavError
from dgnav.io import json_safe, write_json
from dgnav.profiles import PROFILES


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
    from dgnav.data.store import Benchmark

    bench = Benchmark(_benchmark_dir(args.profile, args.root))
    if args.waypoints == "oracle":
        waypoints_for = oracle_factory(bench)
    else:
        from dgnav.mapping.waypoints import load_predictor

        predictor = load_predictor(args.waypoints)
        waypoints_for = lambda scene_id: predictor  # noqa: E731 (one predictor for every scene)
    steps = args.planning_steps or (25 if args.dataset == "RxR_CE" else 15)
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


def _print_table(rows: dict[str, dict], keys) -> None:
    print(f"{'':<10}" + "".join(f"{k:>19}" for k in keys))
    for name, m in rows.items():
        print(f"{name:<10}" + "".join(f"{m[k]:>19.3f}" for k in keys))


def _cmd_train_waypoints(args) -> None:
    from dgnav.stages import pretrain_waypoints

    r = pretrain_waypoints(args.profile, args.seed, args.poses, args.epochs, args.workers)
    print(f"waypoint predictor on val_unseen ({r['learned']['poses']} poses, match radius 0.5 m):")
    _print_table({"learned": r["learned"], "oracle": r["oracle"]},
                 ("matched_frac", "matched_frac_top5", "precision", "error_m", "candidates", "true_waypoints"))
    print(f"-> runs/{args.profile}/waypoints/predictor.pt")


def _cmd_train_view_encoder(args) -> None:
    from dgnav.stages import pretrain_view_encoder

    r = pretrain_view_encoder(args.profile, args.seed, args.poses, args.epochs, args.workers)
    print("view encoder on val_unseen views (threshold 0.5):")
    for k, v in r["val_unseen"].items():
        print(f"  {k:<36} {v:.3f}")
    print(f"-> runs/{args.profile}/view_encoder/view_encoder.pt")


def _cmd_train(args) -> None:
    from dgnav.stages import train_run

    r = train_run(args.profile, args.config, args.resume, args.workers, seed=args.seed)
    how = "reused, already trained" if r.get("reused") else f"Stage A, {r['train_steps']} steps"
    print(f"{r['name']} ({how}): val_seen teacher agreement {r['val_accuracy']:.3f}, "
          f"loss {r['val_loss']:.3f} -> runs/{args.profile}/planners/{r['name']}/planner.pt")
    if "dagger" in r:
        print(f"{r['name']}: DAgger, last iteration {r['dagger']}")


def _cmd_eval(args) -> None:
    from dgnav.eval.summary import format_summary
    from dgnav.mapping.adaptive import GammaConfig, SigmaStats
    from dgnav.stages import evaluate_run

    if args.gamma in ("fixed", "random"):
        gamma = GammaConfig(strategy=args.gamma, gamma_fix=args.gamma_fix)
    else:
        if not args.sigma_stats:
            raise DgnavError(f"--gamma {args.gamma} needs --sigma-stats (a SigmaStats JSON from calibration)")
        gamma = GammaConfig.from_stats(SigmaStats.from_json(Path(args.sigma_stats).read_text()), args.gamma)
    shadow = bool(args.teacher_shadow or args.teacher_first or args.teacher_mix)  # the what-ifs need the shadow
    summary, out = evaluate_run(args.profile, args.name, args.policy, gamma, args.dataset, args.split, args.shuffle,
                                args.waypoints, args.max_episodes, args.workers, args.tag, args.seed,
                                lockstep=args.lockstep, teacher_first=args.teacher_first, teacher_mix=args.teacher_mix,
                                teacher_shadow=shadow)
    print(f"{args.policy}: {format_summary(summary)} -> {out}")
    if shadow:
        from dgnav.eval.records import read_records
        from dgnav.eval.regret import regret_by_step

        for row in regret_by_step(read_records(out / "records.jsonl")):
            print(f"step {row['step']}: " + ", ".join(f"{k} {v:.2f}" for k, v in row.items()
                                                      if isinstance(v, float)))


def _cmd_compare(args) -> None:
    from dgnav.eval.records import read_records
    from dgnav.eval.summary import compare_runs

    runs = []
    for run in (args.run_a, args.run_b):
        path = Path(run)
        path = path / "records.jsonl" if path.is_dir() else path
        if not path.exists():
            raise DgnavError(f"{path}: no records.jsonl (run dgnav eval first)")
        runs.append(read_records(path))
    result = compare_runs(*runs)
    print(f"B - A on {result['episodes']} shared episodes (only in A: {result['only_a']}, only in B: "
          f"{result['only_b']}); paired bootstrap 95 % CI, sign-flip permutation p:")
    for k, r in result.items():
        if isinstance(r, dict):
            print(f"  {k:<5} {r['diff']:+8.2f}  [{r['low']:+.2f}, {r['high']:+.2f}]  p = {r['p_value']:.4f}")


def _cmd_notebooks(args) -> None:
    from dgnav.notebook_runner import run_notebooks

    run_notebooks(args.profile, args.notebooks, cell_timeout_s=args.cell_timeout, only=args.only)


def _cmd_results(args) -> None:
    from dgnav.report import write_results

    print(f"wrote {write_results(args.profile, args.out)}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dgnav", description="DGNav on procedurally generated houses")
    sub = parser.add_subparsers(dest="command", required=True)

    house = sub.add_parser("house", help="generate a house and draw it from above (PNG)")
    house.add_argument("--seed", type=int, default=0)
    house.add_argument("--out", help="PNG path (default house_<seed>.png)")
    house.add_argument("--json", help="also write the SceneSpec JSON here")
    house.add_argument("--shade", action="store_true", help="shade non-navigable space")
    house.set_defaults(func=_cmd_house)

    survey = sub.add_parser("survey-houses", help="generate N consecutive seeds and summarise them")
    survey.add_argument("--n", type=int, default=100)
    survey.add_argument("--start", type=int, default=0)
    survey.set_defaults(func=_cmd_survey)

    bench = sub.add_parser("build-benchmark", help="generate houses, episodes and splits (VLN-CE format)")
    bench.add_argument("--profile", choices=PROFILES, default="quick")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--out", help="output folder (default runs/<profile>/benchmark)")
    bench.add_argument("--workers", type=int, default=2, help="parallel scene builders (same output)")
    bench.add_argument("--force", action="store_true", help="rebuild even if the manifest matches")
    bench.set_defaults(func=_cmd_build_benchmark)

    stats = sub.add_parser("dataset-stats", help="per-split counts and distributions of a built benchmark")
    stats.add_argument("--profile", choices=PROFILES, default="quick")
    stats.add_argument("--root", help="benchmark folder (default runs/<profile>/benchmark)")
    stats.set_defaults(func=_cmd_dataset_stats)

    teach = sub.add_parser("teacher-agent", help="teacher-driven map agent per gamma strategy (Table IV shape)")
    teach.add_argument("--profile", choices=PROFILES, default="quick")
    teach.add_argument("--root", help="benchmark folder (default runs/<profile>/benchmark)")
    teach.add_argument("--dataset", choices=("R2R_CE", "RxR_CE"), default="R2R_CE")
    teach.add_argument("--split", default="val_unseen")
    teach.add_argument("--waypoints", default="oracle", help="'oracle' or a waypoint-predictor checkpoint")
    teach.add_argument("--max-episodes", type=int, default=None, help="paths to run (default all)")
    teach.add_argument("--planning-steps", type=int, default=None, help="default 15 (R2R) / 25 (RxR)")
    teach.add_argument("--seed", type=int, default=0)
    teach.set_defaults(func=_cmd_teacher_agent)

    wp = sub.add_parser("train-waypoints", help="generate depth/heatmap pairs; train and evaluate the predictor")
    wp.add_argument("--profile", choices=PROFILES, default="quick")
    wp.add_argument("--poses", type=int, help="training poses per train scene (val_unseen: a quarter)")
    wp.add_argument("--epochs", type=int)
    wp.add_argument("--workers", type=int, default=2)
    wp.add_argument("--seed", type=int, default=0)
    wp.set_defaults(func=_cmd_train_waypoints)

    ve = sub.add_parser("train-view-encoder", help="render labelled views; pretrain and evaluate the view encoder")
    ve.add_argument("--profile", choices=PROFILES, default="quick")
    ve.add_argument("--poses", type=int, help="panoramas per train scene (val_unseen: a quarter)")
    ve.add_argument("--epochs", type=int)
    ve.add_argument("--workers", type=int, default=2)
    ve.add_argument("--seed", type=int, default=0)
    ve.set_defaults(func=_cmd_train_view_encoder)

    tr = sub.add_parser("train", help="train a planner from a run config (configs/*.yaml): Stage A, then DAgger")
    tr.add_argument("--config", required=True)
    tr.add_argument("--profile", choices=PROFILES, default="quick")
    tr.add_argument("--resume", action="store_true", help="continue the run in its folder")
    tr.add_argument("--workers", type=int, default=2)
    tr.add_argument("--seed", type=int, default=None,
                    help="training seed (default: the config's); k != 0 trains into planners/<name>_seed<k> "
                         "on the same Stage A recordings")
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("eval", help="evaluate a planner / random / teacher policy; resumable per-episode records")
    ev.add_argument("--profile", choices=PROFILES, default="quick")
    ev.add_argument("--name", default="dgnav", help="planner run name (policy planner)")
    ev.add_argument("--policy", choices=("planner", "random", "teacher"), default="planner")
    ev.add_argument("--dataset", choices=("R2R_CE", "RxR_CE"), default="R2R_CE")
    ev.add_argument("--split", default="val_unseen")
    ev.add_argument("--gamma", choices=("fixed", "random", "global_linear", "conditional_linear", "sigmoid",
                                        "exponential"), default="fixed")
    ev.add_argument("--gamma-fix", type=float, default=0.5)
    ev.add_argument("--sigma-stats", help="SigmaStats JSON for the adaptive strategies")
    ev.add_argument("--shuffle", action="store_true", help="give each episode another episode's instruction")
    ev.add_argument("--waypoints", choices=("learned", "oracle"), default="learned")
    ev.add_argument("--max-episodes", type=int)
    ev.add_argument("--tag", help="name of the evaluation folder")
    ev.add_argument("--workers", type=int, default=1, help="processes (episodes sharded, records merged)")
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--lockstep", type=int, default=1,
                    help="episodes run at once per process, the planner batched over them (worth it on a GPU)")
    ev.add_argument("--teacher-shadow", action="store_true",
                    help="note the teacher's choice at every step and print the on-policy regret (eval.regret)")
    ev.add_argument("--teacher-first", type=int, default=0, metavar="K",
                    help="what-if: execute the teacher's choice at the first K decisions (implies --teacher-shadow)")
    ev.add_argument("--teacher-mix", type=float, default=0.0, metavar="Q",
                    help="what-if: execute the teacher's choice at each decision with probability Q "
                         "(implies --teacher-shadow)")
    ev.set_defaults(func=_cmd_eval)

    cmp = sub.add_parser("compare", help="paired comparison of two evaluations on their shared episodes")
    cmp.add_argument("run_a", help="an evaluation folder or records.jsonl")
    cmp.add_argument("run_b")
    cmp.set_defaults(func=_cmd_compare)

    nbs = sub.add_parser("notebooks", help="execute notebooks/NN_*.ipynb in order (the main job)")
    nbs.add_argument("--profile", choices=PROFILES, default=None,
                     help="default: $DGNAV_PROFILE or quick")
    nbs.add_argument("--notebooks", default="notebooks")
    nbs.add_argument("--cell-timeout", type=int, default=None,
                     help="seconds per cell (default per profile: smoke 600, quick 4 h, full 48 h)")
    nbs.add_argument("--only", nargs="*", help="run only notebooks whose names start with these")
    nbs.set_defaults(func=_cmd_notebooks)
    res = sub.add_parser("results", help="assemble the results page from a profile's notebook outputs")
    res.add_argument("--profile", default="quick", choices=PROFILES)
    res.add_argument("--out", default="docs/results.md")
    res.set_defaults(func=_cmd_results)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except DgnavError as exc:
        print(f"dgnav: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
