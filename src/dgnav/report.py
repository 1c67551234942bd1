"""The results page: ``docs/results.md`` assembled from one profile's run of the notebooks.

Everything on the page is read from ``runs/<profile>/`` (the tables the notebooks saved, the
pretraining metrics, the evaluation records); nothing is typed in by hand. The figures are
copied next to the page. ``dgnav results --profile quick --out docs/results.md`` regenerates it
(``make run`` does so after the notebooks).
"""

from __future__ import annotations

import datetime as dt
import json
import shutil
from pathlib import Path

from dgnav.errors import DgnavError
from dgnav.io import atomic_write_bytes
from dgnav.provenance import git_commit

#: (table file stem, the notebook that writes it)
TABLES = (("table1", "05"), ("table1_test", "05"), ("table3", "06"), ("table4", "06"), ("table_sigma_modes", "06"),
          ("table5", "07"), ("table6", "08"))
#: (figure file, caption, notebook)
FIGURES = (
    ("episode.png", "An episode of the benchmark: reference path on the navigation graph", "01"),
    ("waypoint_heatmap.png", "Waypoint heatmap, ground truth vs predicted (val_unseen)", "02"),
    ("fig3_sigma_histogram.png", "Fig. 3: sigma_t on val_seen with the baseline, Gaussian fit", "04"),
    ("fig5_gamma_global_vs_conditional.png", "Fig. 5: gamma_t, global vs conditional strategy", "06"),
    ("fig6_gamma_sigmoid_vs_exponential.png", "Fig. 6: gamma_t under the sigmoid and exponential functions", "06"),
    ("fig7_gamma_mappings.png", "Fig. 7: the calibrated mappings sigma_t -> gamma_t", "06"),
    ("fig8_fixed_vs_dynamic_gamma.png", "Fig. 8: first three steps, fixed vs dynamic gamma (Open3D)", "09"),
    ("fig9_geometry_vs_dgnav.png", "Fig. 9: geometry-only vs DGNav, with the fused edge bias (Open3D)", "09"),
    ("omegas.png", "The learned omegas over training", "09"),
)


def _need(path: Path, notebook: str, profile: str) -> Path:
    if not path.exists():
        raise DgnavError(f"{path} is missing: run notebook {notebook} in the {profile} profile first")
    return path


#: the runs whose planners the page reports: those of ``configs/`` that notebooks 03, 05, 07 and 08 train
PAGE_RUNS = ("baseline", "dgnav", "dgnav_reading", "einst", "esem", "gating", "gating_anneal", "gating_dropout")

#: (planner, how the page names it) of the language checks notebook 05 evaluates
LANGUAGE_CHECKS = (("dgnav", "DGNav"), ("dgnav_reading", "DGNav, reading recipe (configs/dgnav_reading.yaml)"))


#: (planner A, planner B, how the page names B minus A) of the paired comparisons between Table I's rows
ROW_COMPARISONS = (("dgnav", "dgnav_reading", "The reading recipe minus plain DGNav"),
                   ("baseline", "dgnav", "DGNav minus the ETPNav baseline"))


def _table1_records(profile: str, name: str, shuffle: bool = False) -> list[dict]:
    """Records of notebook 05's evaluation of planner ``name`` (val_unseen, fixed gamma 0.5, learned waypoints)."""
    from dgnav.eval.records import read_records
    from dgnav.mapping.adaptive import GammaConfig
    from dgnav.run_paths import RunPaths
    from dgnav.stages import eval_tag

    folder = RunPaths(profile).eval_dir(name, eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=shuffle))
    return read_records(_need(folder / "records.jsonl", "05", profile))


def _paired(c: dict) -> str:
    """SR and SPL of a :func:`~dgnav.eval.summary.compare_runs` result, as the page words them."""
    sr, spl = c["SR"], c["SPL"]
    return (f"SR {sr['diff']:+.2f} points [{sr['low']:+.2f}, {sr['high']:+.2f}] (paired bootstrap 95 % over "
            f"paths), sign-flip p = {sr['p_value']:.4f} (smallest difference detectable at 80 % power: "
            f"{sr['detectable']:.1f}); SPL {spl['diff']:+.2f} [{spl['low']:+.2f}, {spl['high']:+.2f}]")


def language_check(profile: str, name: str = "dgnav", label: str = "DGNav") -> str:
    """The paired comparison of planner ``name`` (true instructions) vs the same checkpoint with shuffled ones."""
    from dgnav.eval.summary import compare_runs, counted

    c = compare_runs(_table1_records(profile, name, shuffle=True), _table1_records(profile, name))
    verdict = ("the planner uses the instruction" if c["SR"]["low"] > 0 else
               "no evidence that the planner uses the instruction (the interval includes 0)")
    return (f"{label} with its true instructions minus the same checkpoint with instructions shuffled across "
            f"paths, on the same val_unseen ({counted(c)}): {_paired(c)}. So: {verdict}.")


def row_comparison(profile: str, a: str, b: str, label: str) -> str:
    """Planner ``b`` minus planner ``a`` on the same val_unseen episodes of Table I (true instructions)."""
    from dgnav.eval.summary import compare_runs, counted

    c = compare_runs(_table1_records(profile, a), _table1_records(profile, b))
    return f"{label}, on the same val_unseen ({counted(c)}): {_paired(c)}."


#: the README's blocks that :func:`update_readme` rewrites (notebook 05's tables), how a block's
#: opening marker starts and the marker that ends it, and the Table I columns they show
README_TABLES = ("table1", "table1_test")
README_OPEN, README_END = "<!-- results:", "<!-- /results -->"
README_COLUMNS = ("TL", "NE ↓", "OSR ↑", "SR ↑", "SPL ↑")


def readme_marker(stem: str) -> str:
    """The comment that opens the README's block for table ``stem``: ``<!-- results: STEM -->``."""
    return f"{README_OPEN} {stem} -->"


def readme_table(table1_md: str, columns=README_COLUMNS) -> str:
    """A Table I markdown table (notebook 05's ``table1.md``, ``table1_test.md``) cut to its first column and
    ``columns``."""
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in table1_md.splitlines()
            if line.startswith("|")]
    if len(rows) < 3 or any(c not in rows[0] for c in columns):
        raise DgnavError(f"Table I has no table with the columns {list(columns)}")
    keep = [0] + [rows[0].index(c) for c in columns]
    lines = ["| " + " | ".join(row[i] for i in keep) + " |" for row in rows]
    lines[1] = "|" + "---|" * len(keep)
    return "\n".join(lines)


def update_readme(readme: str | Path, tables: dict[str, str]) -> list[str]:
    """Rewrite each block from :func:`readme_marker` ``(stem)`` to the next :data:`README_END` in ``readme``
    from ``tables[stem]`` (so the front page shows the run the results page shows). Returns the stems
    rewritten; where none has a block, nothing is written."""
    readme = Path(readme)
    text = readme.read_text() if readme.exists() else ""
    done = []
    for stem, md in tables.items():
        start = text.find(readme_marker(stem))
        if start < 0:
            continue
        end = text.find(README_END, start)
        following = text.find(README_OPEN, start + 1)  # the next block's start, if any
        if end < 0 or 0 <= following < end:
            raise DgnavError(f"{readme}: {readme_marker(stem)} has no {README_END} before the next block")
        text = text[:start] + f"{readme_marker(stem)}\n{readme_table(md)}\n" + text[end:]
        done.append(stem)
    if done:
        atomic_write_bytes(readme, text.encode())
    return done


def _training_commits(run: Path, profile: str) -> str:
    """Which commit trained which of the page's planners (:data:`PAGE_RUNS`, each training seed), from each
    run's config.yaml (e.g. "planners trained at d603aba: a, b"); other planners in the run folder
    (probes) are left out."""
    import yaml

    from dgnav.config import seed_run_name
    from dgnav.stages import training_seeds

    names = {seed_run_name(n, s) for n in PAGE_RUNS for s in training_seeds(profile)}
    by_commit: dict[str, list[str]] = {}
    for cfg in sorted(run.glob("planners/*/config.yaml")):
        if cfg.parent.name not in names:
            continue
        commit = (yaml.safe_load(cfg.read_text()) or {}).get("git_commit") or "unknown"
        by_commit.setdefault(commit[:7], []).append(cfg.parent.name)
    if not by_commit:
        return "no planner trained yet"
    return "planners trained at " + "; ".join(f"{c}: {', '.join(names)}" for c, names in by_commit.items())


def _spread_note(profile: str) -> str:
    from dgnav.stages import training_seeds

    seeds, full = training_seeds(profile), training_seeds("full")
    if len(seeds) == 1:
        return (f"Intervals are bootstrap 95 % over paths, with one training seed ({seeds[0]}; the full profile "
                f"trains {len(full)}: {', '.join(map(str, full))}). They leave out the training seed's own "
                "variance: a paired difference between two trained rows includes what another seed would change.")
    return (f"Trained models are run with {len(seeds)} training seeds ({', '.join(map(str, seeds))}): their cells "
            "give the mean ± std across seeds; other cells and the language check (first seed) give bootstrap "
            "95 % intervals over paths.")


def write_results(profile: str = "quick", out: str | Path = "docs/results.md", runs_root: str | Path = "runs",
                  readme: str | Path | None = None) -> Path:
    """Assemble the results page of ``profile``; figures go to ``<out dir>/figures/``. ``readme``: a
    README whose Table I blocks (:func:`update_readme`) are rewritten from the same run."""
    run = Path(runs_root) / profile
    out = Path(out)
    fig_dir = out.parent / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    manifest = json.loads(_need(run / "benchmark" / "manifest.json", "01", profile).read_text())
    wp = json.loads(_need(run / "waypoints" / "metrics.json", "02", profile).read_text())
    ve = json.loads(_need(run / "view_encoder" / "metrics.json", "02", profile).read_text())
    commit = git_commit(short=True)
    lines = [
        f"# Results ({profile} profile)", "",
        f"Generated by `dgnav results --profile {profile} --out {out}` on {dt.date.today().isoformat()} "
        f"from the notebooks' outputs in `runs/{profile}/` (page written at commit {commit}; "
        f"{_training_commits(run, profile)}). Every number is ours, "
        "measured on our procedurally generated benchmark (pybullet houses, generated instructions) with our "
        "CPU-sized models; the paper's numbers, measured on Matterport3D with a BERT-sized planner, are shown "
        "beside them for reference only. " + _spread_note(profile), "",
        "## The benchmark and the pretrained parts", "",
        f"Benchmark version {manifest.get('version', 1)}. Episodes per set and split: "
        + ", ".join(f"{k} {v}" for k, v in manifest["counts"].items()) + "; unseen houses: "
        + ", ".join(f"{split} {len(manifest['scenes'][split])}" for split in ("val_unseen", "test")) + ".", "",
        f"- Waypoint predictor on val_unseen: matched (of min(true, 5)) {wp['learned']['matched_frac_top5']:.3f} "
        f"(oracle NMS on the ground truth {wp['oracle']['matched_frac_top5']:.3f}), matched error "
        f"{wp['learned']['error_m']:.3f} m.",
        "- View encoder on val_unseen views: " + ", ".join(f"{k} {v:.3f}" for k, v in ve["val_unseen"].items()
                                                            if isinstance(v, float)) + ".", "",
        "## Does the planner use the instruction?", "",
    ]
    lines += [f"- {language_check(profile, name, label)}" for name, label in LANGUAGE_CHECKS] + [""]
    lines += ["## Table I's rows against each other", ""]
    lines += [f"- {row_comparison(profile, a, b, label)}" for a, b, label in ROW_COMPARISONS] + [""]
    for stem, notebook in TABLES:
        lines += [_need(run / "tables" / f"{stem}.md", notebook, profile).read_text(), ""]
    lines += ["## Figures", ""]
    for name, caption, notebook in FIGURES:
        src = _need(run / "figures" / name, notebook, profile)
        if src.resolve() != (fig_dir / name).resolve():  # the page may sit in the run folder itself
            shutil.copyfile(src, fig_dir / name)
        lines += [f"**{caption}**", "", f"![{caption}](figures/{name})", ""]
    atomic_write_bytes(out, "\n".join(lines).encode())
    if readme is not None and not update_readme(
            readme, {stem: (run / "tables" / f"{stem}.md").read_text() for stem in README_TABLES}):
        raise DgnavError(f"{readme}: no {readme_marker(README_TABLES[0])} ... {README_END} block to write "
                         "Table I into")
    return out
