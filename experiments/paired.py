"""Paired SR differences B - A on quick val_unseen (true words, teacher-shadow evaluations).

    python experiments/paired.py A B [A2 B2 ...]

Names are planner folders under runs/quick/eval/ (a path relative to it reaches
the evaluations of another run folder, e.g. a copy of runs/ made for an experiment).
"""
import sys
from pathlib import Path

from dgnav.errors import DgnavError
from dgnav.eval.records import read_records
from dgnav.eval.summary import compare_runs

TAG = "R2R_CE_val_unseen_fixed0.5_learned_shadow"


def main():
    args = sys.argv[1:]
    for a, b in zip(args[::2], args[1::2]):
        paths = [Path(f"runs/quick/eval/{n}/{TAG}/records.jsonl") for n in (a, b)]
        for path in paths:
            if not path.exists():
                raise DgnavError(f"{path}: no such evaluation (python experiments/eval_pair.py NAME makes it)")
        ra, rb = (read_records(path) for path in paths)
        c = compare_runs(ra, rb)["SR"]
        print(f"{b} - {a}: SR {c['diff']:+.2f} [{c['low']:+.2f}, {c['high']:+.2f}] p {c['p_value']:.4f}")


if __name__ == "__main__":
    main()
