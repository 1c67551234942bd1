"""Two trained planners over the same training seeds, paired on quick val_unseen (docs/findings.md).

    python experiments/seed_pairs.py REFERENCE OTHER SEED [SEED ...] [--shuffle]

REFERENCE and OTHER are planner names trained with each SEED (seed k > 0 lives in
``runs/quick/planners/<name>_seed<k>``). Both are evaluated at fixed gamma 0.5 m on all of quick
R2R-CE val_unseen (reusing evaluations that exist; ``--shuffle`` evaluates OTHER with the words
shuffled across paths too). It prints each planner's SR and SPL by seed and OTHER minus REFERENCE,
paired over paths within each seed and over the seeds' mean (:func:`dgnav.stages.paired_note`).
"""

from __future__ import annotations

import sys

import numpy as np

from dgnav.eval.records import read_records
from dgnav.stages import evaluate_seeds, paired_note


def sr_by_seed(folders) -> list[float]:
    """SR (%) of each evaluation folder, in the order given (one per training seed)."""
    return [100.0 * np.mean([r["metrics"]["SR"] for r in read_records(f / "records.jsonl")]) for f in folders]


def main(reference: str, other: str, seeds: tuple[int, ...], shuffle: bool, profile: str = "quick") -> None:
    runs = {reference: evaluate_seeds(profile, reference, seeds, workers=2),
            other: evaluate_seeds(profile, other, seeds, workers=2)}
    if shuffle:
        runs[f"{other}, shuffled words"] = evaluate_seeds(profile, other, seeds, shuffle=True, workers=2)
    for label, (summary, folders) in runs.items():
        sr = " / ".join(f"{v:.2f}" for v in sr_by_seed(folders))
        print(f"{label:<40} SR {sr} (mean {summary['SR']['mean']:.2f}), "
              f"SPL mean {summary['SPL']['mean']:.2f}")
    print(paired_note((reference, runs[reference][1]), {label: r[1] for label, r in runs.items() if label != reference},
                      seeds))


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--shuffle"]
    if len(args) < 3:
        sys.exit(__doc__)
    main(args[0], args[1], tuple(int(s) for s in args[2:]), "--shuffle" in sys.argv[1:])
