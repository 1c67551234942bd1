"""Table VI (node gating, geometric dropout, annealing) on planners that read, over their training
seeds (docs/findings.md, "Table VI on the planner that reads").

    python experiments/table6_reading.py SEED [SEED ...]

Notebook 08's table, with its four planners trained by the reading recipe (configs/dgnav_reading.yaml)
instead of the plain one: ``dgnav_reading`` and ``gating_reading``, ``gating_dropout_reading`` and
``gating_anneal_reading`` (``experiments/configs/<name>.yaml``, trained beforehand with ``dgnav train
--profile quick --config ... --seed K``). Each is evaluated, as in notebook 08, with the calibrated
dynamic gamma on all of quick R2R-CE val_unseen (reusing evaluations that exist). It prints the table
(means over the seeds) beside the paper's rows, SR and the node gate (mean, 99th percentile, largest)
by seed, then each row against DGNav, paired over paths within each seed and over the seeds' mean
(:func:`dgnav.stages.paired_note`).
"""

from __future__ import annotations

import sys

from seed_pairs import sr_by_seed  # experiments/ is sys.path[0] when run as a script

from dgnav.eval import paper
from dgnav.eval.tables import PAPER_COLUMNS, ColumnGroup, ResultTable
from dgnav.mapping.adaptive import GammaConfig
from dgnav.stages import evaluate_seeds, load_sigma_stats, node_gate_values, paired_note, power_note_of

ROWS = {(False, False, False): "dgnav_reading", (True, False, False): "gating_reading",
        (True, True, False): "gating_dropout_reading", (True, True, True): "gating_anneal_reading"}


def gate_spread(profile: str, name: str, seed: int) -> tuple[float, float, float]:
    """The mean (:func:`dgnav.stages.node_gate_means`'), 99th percentile and largest element of a gated
    planner's node gate over the graph tokens of 64 Stage A val_seen rollouts
    (:func:`dgnav.stages.node_gate_values`): whether a mean near the start (3.35e-4) hides features the
    gate does scale."""
    import torch

    from dgnav.config import seed_run_name
    from dgnav.model.policy import load_planner
    from dgnav.run_paths import RunPaths
    from dgnav.train.stage_a_data import stage_a_samples

    paths = RunPaths(profile)
    _, val = stage_a_samples(paths, "R2R_CE", progress=False)
    flat = node_gate_values(load_planner(paths.planner(seed_run_name(name, seed)), "cpu").eval(), val)
    return float(flat.mean()), float(torch.quantile(flat, 0.99)), float(flat.max())


def main(seeds: tuple[int, ...], profile: str = "quick") -> None:
    dynamic = GammaConfig.from_stats(load_sigma_stats(profile), "conditional_linear")
    evals = {flags: evaluate_seeds(profile, name, seeds, gamma=dynamic, workers=2) for flags, name in ROWS.items()}
    table = ResultTable(f"Table VI on the reading recipe, seeds {list(seeds)} (mean over seeds)",
                        ("model", "gate", "drop", "ann"), (ColumnGroup("val_unseen", PAPER_COLUMNS["VI"]),))
    for flags, (summary, _) in evals.items():
        table.add([ROWS[flags]] + ["yes" if f else "-" for f in flags], summary)
    for flags, values in paper.TABLE_VI.items():
        table.add(["paper"] + ["yes" if f else "-" for f in flags], values)
    print(table.markdown())
    for flags, (_, folders) in evals.items():
        gate = "-"
        if flags[0]:  # gated
            spread = [gate_spread(profile, ROWS[flags], s) for s in seeds]  # (mean, p99, largest) by seed
            gate = ", ".join(f"{label} {' / '.join(f'{row[i]:.2e}' for row in spread)}"
                             for i, label in enumerate(("mean", "99th percentile", "largest")))
        print(f"{ROWS[flags]:<24} SR {' / '.join(f'{v:.2f}' for v in sr_by_seed(folders))}; node gate {gate}")
    folders = {ROWS[flags]: f for flags, (_, f) in evals.items()}
    print(power_note_of(folders["dgnav_reading"], list(folders.values())))
    print(paired_note(("dgnav_reading", folders["dgnav_reading"]),
                      {n: f for n, f in folders.items() if n != "dgnav_reading"}, seeds))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(tuple(int(s) for s in sys.argv[1:]))
