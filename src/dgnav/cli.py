"""The ``dgnav`` command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dgnav.errors import DgnavError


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


def _cmd_notebooks(args) -> None:
    from dgnav.notebook_runner import run_notebooks

    run_notebooks(args.profile, args.notebooks, cell_timeout_s=args.cell_timeout, only=args.only)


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
    bench.add_argument("--profile", choices=("smoke", "quick", "full"), default="quick")
    bench.add_argument("--seed", type=int, default=0)
    bench.add_argument("--out", help="output folder (default runs/<profile>/benchmark)")
    bench.add_argument("--workers", type=int, default=2, help="parallel scene builders (same output)")
    bench.add_argument("--force", action="store_true", help="rebuild even if the manifest matches")
    bench.set_defaults(func=_cmd_build_benchmark)

    stats = sub.add_parser("dataset-stats", help="per-split counts and distributions of a built benchmark")
    stats.add_argument("--profile", choices=("smoke", "quick", "full"), default="quick")
    stats.add_argument("--root", help="benchmark folder (default runs/<profile>/benchmark)")
    stats.set_defaults(func=_cmd_dataset_stats)

    nbs = sub.add_parser("notebooks", help="execute notebooks/NN_*.ipynb in order (the main job)")
    nbs.add_argument("--profile", choices=("smoke", "quick", "full"), default=None,
                     help="default: $DGNAV_PROFILE or quick")
    nbs.add_argument("--notebooks", default="notebooks")
    nbs.add_argument("--cell-timeout", type=int, default=1800, help="seconds per cell")
    nbs.add_argument("--only", nargs="*", help="run only notebooks whose names start with these")
    nbs.set_defaults(func=_cmd_notebooks)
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
