"""Are a planner's wrong moves near-ties? On teacher-shadow evaluation records.

    python experiments/regret_ties.py EVAL_DIR [EVAL_DIR ...]

EVAL_DIR: a folder of an evaluation with the teacher shadow (``dgnav eval --teacher-shadow``,
e.g. runs/quick/eval/dgnav/R2R_CE_val_unseen_fixed0.5_learned_shadow). Over the decisions where
both the planner and the teacher move to a ghost, prints how often another ghost lies within
0.25 / 0.5 / 1 m (geodesic distance to the goal) of the teacher's, i.e. how ambiguous the label
is, and the share of the planner's moves whose regret (its ghost's distance minus the best
ghost's, :mod:`dgnav.eval.regret`) is at most 0.25 / 0.5 / 1 / 2 m.
"""
import sys

import numpy as np

from dgnav.errors import DgnavError
from dgnav.eval.records import read_records

TIES_M = (0.25, 0.5, 1.0)
REGRETS_M = (0.25, 0.5, 1.0, 2.0)


def main():
    for folder in sys.argv[1:]:
        records = read_records(f"{folder}/records.jsonl")
        if not records or "shadow" not in records[0]:
            raise DgnavError(f"{folder}: no teacher-shadow records (run dgnav eval --teacher-shadow)")
        regret, tie_gap, ghosts, agree = [], [], [], 0
        for record in records:
            for step in record["shadow"]:
                dist = {k: v for k, v in step["ghost_m"].items() if v is not None}
                teacher, choice = str(step["teacher"]), str(step["choice"])
                if step["teacher"] < 0 or step["choice"] < 0 or teacher not in dist or choice not in dist:
                    continue
                others = [v - dist[teacher] for k, v in dist.items() if k != teacher]
                tie_gap.append(min(others, default=np.inf))
                regret.append(dist[choice] - dist[teacher])
                ghosts.append(len(dist))
                agree += choice == teacher
        regret, tie_gap = np.array(regret), np.array(tie_gap)
        print(f"{folder}: {len(regret)} decisions where both move, {np.mean(ghosts):.1f} ghosts each, "
              f"the teacher's ghost chosen at {100 * agree / len(regret):.1f} %")
        print("  another ghost within X m of the teacher's: "
              + ", ".join(f"{x} m {100 * np.mean(tie_gap <= x):.1f} %" for x in TIES_M))
        print("  planner's regret at most X m: "
              + ", ".join(f"{x} m {100 * np.mean(regret <= x):.1f} %" for x in REGRETS_M))


if __name__ == "__main__":
    main()
