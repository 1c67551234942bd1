"""``dgnav`` commands of the experiment: pretraining, planner training, evaluation, comparison,
the notebook sequence and the results page."""

from __future__ import annotations

from pathlib import Path

from dgnav.cli.arguments import add_profile
from dgnav.errors import ConfigError, DgnavError
from dgnav.mapping.adaptive import STRATEGIES


def _print_table(rows: dict[str, dict], keys) -> None:
    print(f"{'':<10}" + "".join(f"{k:>19}" for k in keys))
    for name, m in rows.items():
        print(f"{name:<10}" + "".join(f"{m[k]:>19.3f}" for k in keys))


def _device(args) -> tuple[str, str]:
    """(--device resolved, --precision checked): a missing GPU fails here, naming the option."""
    from dgnav.devices import check_precision, resolve_device

    device = resolve_device(args.device, "--device")
    return str(device), check_precision(args.precision, device, "--precision")


def _is_main() -> bool:
    """False on torchrun's ranks other than 0, which train their shares quietly."""
    from dgnav.train import distributed

    return distributed.is_main()


def _cmd_train_waypoints(args) -> None:
    from dgnav.stages import pretrain_waypoints

    device, precision = _device(args)
    r = pretrain_waypoints(args.profile, args.seed, args.poses, args.epochs, args.workers, device=device,
                           precision=precision)
    if not _is_main():
        return
    print(f"waypoint predictor on val_unseen ({r['learned']['poses']} poses, match radius 0.5 m):")
    _print_table({"learned": r["learned"], "oracle": r["oracle"]},
                 ("matched_frac", "matched_frac_top5", "precision", "error_m", "candidates", "true_waypoints"))
    print(f"-> runs/{args.profile}/waypoints/predictor.pt")


def _cmd_train_view_encoder(args) -> None:
    from dgnav.stages import pretrain_view_encoder

    device, precision = _device(args)
    r = pretrain_view_encoder(args.profile, args.seed, args.poses, args.epochs, args.workers, device=device,
                              precision=precision)
    if not _is_main():
        return
    print("view encoder on val_unseen views (threshold 0.5):")
    for k, v in r["val_unseen"].items():
        print(f"  {k:<36} {v:.3f}")
    print(f"-> runs/{args.profile}/view_encoder/view_encoder.pt")


def _cmd_train(args) -> None:
    from dgnav.stages import train_run

    r = train_run(args.profile, args.config, args.resume, args.workers, seed=args.seed, device=args.device,
                  precision=args.precision)  # None: the run config's
    if not _is_main():
        return
    how = "reused, already trained" if r.get("reused") else f"Stage A, {r['train_steps']} steps"
    print(f"{r['name']} ({how}): val_seen teacher agreement {r['val_accuracy']:.3f}, "
          f"loss {r['val_loss']:.3f} -> runs/{args.profile}/planners/{r['name']}/planner.pt")
    if "dagger" in r:
        print(f"{r['name']}: DAgger, last iteration {r['dagger']}")


def _cmd_eval(args) -> None:
    from dgnav.eval.summary import format_summary
    from dgnav.mapping.adaptive import GammaConfig, SigmaStats
    from dgnav.stages import evaluate_run, sigma_stats_path

    if args.gamma_fix is not None and args.gamma != "fixed":
        raise ConfigError(f"--gamma-fix sets the fixed rule's gamma; --gamma {args.gamma} takes "
                          + ("its range from GammaConfig" if args.gamma == "random" else
                             "gamma_fix (its top and its fallback) from the sigma statistics, their gamma_max"))
    if args.gamma in ("fixed", "random"):
        gamma = GammaConfig(strategy=args.gamma, gamma_fix=0.5 if args.gamma_fix is None else args.gamma_fix)
    else:
        stats = Path(args.sigma_stats) if args.sigma_stats else sigma_stats_path(args.profile)
        if not stats.exists():
            raise DgnavError(f"--gamma {args.gamma} needs sigma statistics: {stats} is missing (write it with "
                             f"`dgnav calibrate --profile {args.profile}`, or name a file with --sigma-stats)")
        gamma = GammaConfig.from_stats(SigmaStats.from_json(stats.read_text()), args.gamma)
    shadow = bool(args.teacher_shadow or args.teacher_first or args.teacher_mix)  # the what-ifs need the shadow
    device, precision = _device(args)
    summary, out = evaluate_run(args.profile, args.name, args.policy, gamma, args.dataset, args.split, args.shuffle,
                                args.waypoints, args.max_episodes, args.workers, args.tag, args.seed,
                                lockstep=args.lockstep, teacher_first=args.teacher_first, teacher_mix=args.teacher_mix,
                                teacher_shadow=shadow, device=device, precision=precision)
    print(f"{args.policy}: {format_summary(summary)} -> {out}")
    if shadow:
        from dgnav.eval.records import read_records
        from dgnav.eval.regret import regret_by_step

        records = read_records(out / "records.jsonl")
        for row in regret_by_step(records):
            print(f"step {row['step']}: " + ", ".join(f"{k} {v:.2f}" for k, v in row.items()
                                                      if isinstance(v, float)))
        if all("policy_p" in note for r in records for note in r["shadow"]):  # planner notes made since they keep it
            from dgnav.eval.frontier import backtrack_ranks

            print("the way back (off route, where the teacher returns to an earlier ghost):",
                  ", ".join(f"{k} {v:g}" for k, v in backtrack_ranks(records).items() if v is not None))


def _cmd_calibrate(args) -> None:
    from dgnav.stages import calibrate_sigma, sigma_stats_path

    stats, sigmas = calibrate_sigma(args.profile, args.name, args.dataset, args.dispersion_mode, args.max_quantile,
                                    workers=args.workers)
    print(f"sigma_t of {args.name} on {args.dataset} val_seen ({len(sigmas)} steps, {args.dispersion_mode}): "
          f"median {stats.sigma_med:.4f}, {stats.max_quantile:g} quantile {stats.sigma_max:.4f}, "
          f"mean {stats.mean:.4f}, std {stats.std:.4f}, normality p {stats.normality_p:.3g}; "
          f"global linear gamma = {stats.alpha:.3f} - {stats.beta:.3f} * sigma in [{stats.gamma_min:g}, "
          f"{stats.gamma_max:g}] m (eq. 2) "
          f"-> {sigma_stats_path(args.profile, args.dispersion_mode)}")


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
    result = compare_runs(*runs, by=args.by)
    print(f"B - A on {result['episodes']} shared episodes, {result['paths']} paths, {result['houses']} houses "
          f"(only in A: {result['only_a']}, only in B: {result['only_b']}); paired bootstrap 95 % CI and "
          f"sign-flip permutation p over whole {args.by}s:")
    for k, r in result.items():
        if isinstance(r, dict):
            print(f"  {k:<5} {r['diff']:+8.2f}  [{r['low']:+.2f}, {r['high']:+.2f}]  p = {r['p_value']:.4f}")


def _cmd_notebooks(args) -> None:
    from dgnav.notebook_runner import run_notebooks

    run_notebooks(args.profile, args.notebooks, cell_timeout_s=args.cell_timeout, only=args.only)


def _cmd_results(args) -> None:
    from dgnav.report import README_TABLES, readme_marker, write_results

    ours = Path("README.md")  # the repository's, when run from its root
    readme = args.readme if args.readme is not None else (
        str(ours) if args.profile == "quick" and Path(args.out) == Path("docs/results.md") and ours.exists()
        and any(readme_marker(stem) in ours.read_text() for stem in README_TABLES) else None)
    print(f"wrote {write_results(args.profile, args.out, readme=readme or None)}"
          + (f" and the Table I blocks of {readme}" if readme else ""))



def _device_options(parser, default) -> None:
    """--device and --precision; ``default`` None leaves them to the run config."""
    from dgnav.device_settings import DEVICE_HELP, PRECISIONS  # torch-free: --help stays fast

    config = " (default: the run config's device, auto)" if default is None else " (default auto)"
    parser.add_argument("--device", default=default, help=f"where the models run: {DEVICE_HELP}{config}")
    parser.add_argument("--precision", choices=PRECISIONS, default=None if default is None else "fp32",
                        help="bf16: autocast on CUDA only" + (" (default: the run config's, fp32)" if default is None
                                                              else " (default fp32)"))


def add_commands(sub) -> None:
    """Register train-waypoints, train-view-encoder, train, eval, calibrate, compare, notebooks and results."""
    for name, help_, poses_help, func in (
            ("train-waypoints", "generate depth/heatmap pairs; train and evaluate the predictor",
             "training poses per train scene (val_unseen: a quarter)", _cmd_train_waypoints),
            ("train-view-encoder", "render labelled views; pretrain and evaluate the view encoder",
             "panoramas per train scene (val_unseen: a quarter)", _cmd_train_view_encoder)):
        pre = sub.add_parser(name, help=help_)
        add_profile(pre)
        pre.add_argument("--poses", type=int, help=poses_help)
        pre.add_argument("--epochs", type=int)
        pre.add_argument("--workers", type=int, default=2)
        pre.add_argument("--seed", type=int, default=0)
        _device_options(pre, "auto")
        pre.set_defaults(func=func)

    tr = sub.add_parser("train", help="train a planner from a run config (configs/*.yaml): Stage A, then DAgger")
    tr.add_argument("--config", required=True)
    add_profile(tr)
    tr.add_argument("--resume", action="store_true", help="continue the run in its folder")
    tr.add_argument("--workers", type=int, default=2)
    tr.add_argument("--seed", type=int, default=None,
                    help="training seed (default: the config's); k != 0 trains into planners/<name>_seed<k> "
                         "on the same Stage A recordings")
    _device_options(tr, None)
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("eval", help="evaluate a planner / random / teacher policy; resumable per-episode records")
    add_profile(ev)
    ev.add_argument("--name", default="dgnav", help="planner run name (policy planner)")
    ev.add_argument("--policy", choices=("planner", "random", "teacher"), default="planner")
    ev.add_argument("--dataset", choices=("R2R_CE", "RxR_CE"), default="R2R_CE")
    ev.add_argument("--split", default="val_unseen")
    ev.add_argument("--gamma", choices=STRATEGIES, default="fixed")
    ev.add_argument("--gamma-fix", type=float, help="the fixed rule's gamma in m (default 0.5)")
    ev.add_argument("--sigma-stats", help="SigmaStats JSON for the adaptive strategies "
                                          "(default: runs/<profile>/sigma_stats.json, from dgnav calibrate)")
    ev.add_argument("--shuffle", action="store_true", help="give each episode another episode's instruction")
    ev.add_argument("--waypoints", choices=("learned", "oracle"), default="learned")
    ev.add_argument("--max-episodes", type=int)
    ev.add_argument("--tag", help="name of the evaluation folder")
    ev.add_argument("--workers", type=int, default=2,
                    help="processes (episodes sharded, records merged: the same records for any number)")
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
    _device_options(ev, "auto")
    ev.set_defaults(func=_cmd_eval)

    from dgnav.mapping.adaptive import DISPERSION_MODES  # numpy only: --help stays fast

    cal = sub.add_parser("calibrate", help="fit the sigma_t statistics the adaptive gamma strategies need, on a "
                                           "fixed-gamma planner's val_seen rollouts (notebook 04)")
    add_profile(cal)
    cal.add_argument("--name", default="baseline",
                     help="planner run name (default: the ETPNav baseline, as notebook 04)")
    cal.add_argument("--dataset", choices=("R2R_CE", "RxR_CE"), default="R2R_CE")
    cal.add_argument("--dispersion-mode", choices=DISPERSION_MODES, default="linear",
                     help="how sigma_t spreads the waypoint angles (docs/design.md 2.3; default linear)")
    cal.add_argument("--max-quantile", type=float, default=0.99, help="the quantile taken as sigma_max")
    cal.add_argument("--workers", type=int, default=2)
    cal.set_defaults(func=_cmd_calibrate)

    cmp = sub.add_parser("compare", help="paired comparison of two evaluations on their shared episodes")
    cmp.add_argument("run_a", help="an evaluation folder or records.jsonl")
    cmp.add_argument("run_b")
    cmp.add_argument("--by", choices=("path", "house"), default="path",
                     help="the cluster resampled and sign-flipped whole (default path; house: over new houses)")
    cmp.set_defaults(func=_cmd_compare)

    nbs = sub.add_parser("notebooks", help="execute notebooks/NN_*.ipynb in order (the main job)")
    add_profile(nbs)
    nbs.add_argument("--notebooks", default="notebooks")
    nbs.add_argument("--cell-timeout", type=int, default=None,
                     help="seconds per cell (default per profile: smoke 600, quick 4 h, full 48 h)")
    nbs.add_argument("--only", nargs="*", help="run only notebooks whose names start with these")
    nbs.set_defaults(func=_cmd_notebooks)
    res = sub.add_parser("results", help="assemble the results page from a profile's notebook outputs")
    add_profile(res)
    res.add_argument("--out", default="docs/results.md")
    res.add_argument("--readme", default=None,
                     help="a README whose Table I blocks to rewrite from the same run (default: ./README.md, if "
                          "it has one, for the quick profile written to docs/results.md; '' for none)")
    res.set_defaults(func=_cmd_results)
