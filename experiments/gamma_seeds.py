"""Tables III and IV's gamma rules on a planner that reads, over its training seeds (docs/findings.md,
"What the paper's ablations show here, and how far to trust them").

    python experiments/gamma_seeds.py NAME SEED [SEED ...]

NAME is a planner trained with each SEED (``dgnav_reading`` 0 1 2: ``runs/quick/planners/
dgnav_reading``, ``dgnav_reading_seed1``, ``dgnav_reading_seed2``). Each is evaluated under every
row of notebook 06 (Table III's four strategy / function rows, Table IV's fixed 0.25 / 0.40 / 0.50,
random and dynamic gamma on R2R-CE and RxR-CE, the circular sigma_t) on all of quick val_unseen,
reusing the evaluations that exist. Per row it prints SR by seed and N_node, then each row minus
the dynamic (conditional linear) row, paired over paths within each seed and over the seeds' mean
(:func:`dgnav.stages.paired_note`), and the smallest difference of the seeds' mean the paths
detect (80 % power, 5 % level; :func:`dgnav.eval.summary.compare_seed_means`).
"""

from __future__ import annotations

import sys

from dgnav.eval.records import read_records
from dgnav.eval.summary import compare_seed_means
from dgnav.mapping.adaptive import GammaConfig, table_iii_configs, table_iv_configs
from dgnav.stages import evaluate_many, load_sigma_stats, paired_note


def main(name: str, seeds: tuple[int, ...], profile: str = "quick") -> None:
    stats = load_sigma_stats(profile)
    dynamic = GammaConfig.from_stats(stats, "conditional_linear")
    r2r = {**table_iii_configs(stats), **table_iv_configs(stats),
           "circular sigma": GammaConfig.from_stats(load_sigma_stats(profile, "circular"), "conditional_linear")}
    r2r.pop("dynamic")  # the same config as "conditional linear"
    for dataset, gammas, reference in (("R2R_CE", r2r, "conditional linear"),
                                       ("RxR_CE", table_iv_configs(stats), "dynamic")):
        assert gammas[reference] == dynamic
        rows = evaluate_many(profile, name, gammas, dataset=dataset, workers=2, seeds=seeds)
        print(f"\n{dataset} val_unseen, {name} at seeds {list(seeds)}")
        for row, r in rows.items():
            s = r["summary"]
            spread = f" (std over seeds {s['SR']['std']:.2f})" if len(seeds) > 1 else ""
            print(f"  {row:<24} SR {s['SR']['mean']:5.2f}{spread}, N_node {s['num_nodes']['mean']:5.2f}")
        others = {row: r["dirs"] for row, r in rows.items() if row != reference}
        print(paired_note((reference, rows[reference]["dirs"]), others, seeds))
        runs = {row: [read_records(d / "records.jsonl") for d in r["dirs"]] for row, r in rows.items()}
        detectable = [compare_seed_means(runs[reference], runs[row])["SR"]["detectable"] for row in others]
        print(f"  the seeds' mean detects a paired SR difference of {min(detectable):.2f}-{max(detectable):.2f} points")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    main(sys.argv[1], tuple(int(s) for s in sys.argv[2:]))
