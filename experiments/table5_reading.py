"""Table V (which terms of the dynamic edge fusion matter) on planners that read, over their
training seeds (docs/findings.md, "Table V on the planner that reads").

    python experiments/table5_reading.py SEED [SEED ...]

Notebook 07's table, with its four planners trained by the reading recipe (configs/dgnav_reading.yaml)
instead of the plain one: ``baseline_reading`` (E_geo only, ETPNav's bias), ``esem_reading``
(+ omega_1 E_sem), ``einst_reading`` (+ omega_2 E_inst) and ``dgnav_reading`` (both); the first three
are ``experiments/configs/<name>.yaml``, trained beforehand with ``dgnav train --profile quick
--config ... --seed K``. Each is evaluated, as in notebook 07, with the calibrated dynamic gamma on
all of quick R2R-CE val_unseen (reusing evaluations that exist). It prints the table (means over
the seeds), SR by seed and the last epoch's omegas, then each row against the baseline and against
DGNav, paired over paths within each seed and over the seeds' mean (:func:`dgnav.stages.paired_note`).
"""

from __future__ import annotations

import json
import sys

from seed_pairs import sr_by_seed  # experiments/ is sys.path[0] when run as a script

from dgnav.config import seed_run_name
from dgnav.eval.tables import PAPER_COLUMNS, ColumnGroup, ResultTable
from dgnav.mapping.adaptive import GammaConfig
from dgnav.profiles import get_profile
from dgnav.stages import evaluate_seeds, load_sigma_stats, paired_note, power_note_of

ROWS = {(False, False): "baseline_reading", (True, False): "esem_reading", (False, True): "einst_reading",
        (True, True): "dgnav_reading"}


def last_omegas(profile: str, name: str, seed: int) -> str:
    """The last epoch's omega_sem / omega_inst of every graph layer (metrics.jsonl), e.g. 'sem 0.36/0.35'."""
    path = get_profile(profile).run_dir() / "planners" / seed_run_name(name, seed) / "metrics.jsonl"
    last = [json.loads(line) for line in path.read_text().splitlines() if line.strip()][-1]
    parts = []
    for term in ("sem", "inst"):
        values = [v for k, v in sorted(last.items()) if k.startswith(f"omega_{term}_l")]
        if values:
            parts.append(f"{term} {'/'.join(f'{v:.2f}' for v in values)}")
    return ", ".join(parts) or "-"


def main(seeds: tuple[int, ...], profile: str = "quick") -> None:
    dynamic = GammaConfig.from_stats(load_sigma_stats(profile), "conditional_linear")
    evals = {key: evaluate_seeds(profile, name, seeds, gamma=dynamic, workers=2) for key, name in ROWS.items()}
    table = ResultTable(f"Table V on the reading recipe, seeds {list(seeds)} (mean over seeds)",
                        ("model", "E_sem", "E_inst"), (ColumnGroup("val_unseen", PAPER_COLUMNS["V"]),))
    for (sem, inst), (summary, _) in evals.items():
        table.add([ROWS[(sem, inst)], "yes" if sem else "-", "yes" if inst else "-"], summary)
    print(table.markdown())
    for key, (_, folders) in evals.items():
        omegas = "; ".join(f"seed {s}: {last_omegas(profile, ROWS[key], s)}" for s in seeds)
        print(f"{ROWS[key]:<18} SR {' / '.join(f'{v:.2f}' for v in sr_by_seed(folders))}; omegas {omegas}")
    folders = {ROWS[key]: f for key, (_, f) in evals.items()}
    print(power_note_of(folders["baseline_reading"], list(folders.values())))
    for reference in ("baseline_reading", "dgnav_reading"):
        print(paired_note((reference, folders[reference]),
                          {n: f for n, f in folders.items() if n != reference}, seeds))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(tuple(int(s) for s in sys.argv[1:]))
