"""Frontier memory (dgnav.agent.frontier_memory) for one planner: its weight chosen on val_seen,
its effect measured on val_unseen.

    python experiments/frontier_memory.py NAME

1. The plain planner on val_seen with the teacher shadow: how it ranks the way back
   (:func:`~dgnav.eval.frontier.backtrack_ranks`) and the first-order agreement of frontier
   memory at each weight w = 0, 0.1, ..., 1 on its own decisions
   (:func:`~dgnav.eval.frontier.memory_agreement`). The weight with the highest agreement over
   all decisions is chosen (val_seen only: val_unseen never chooses it).
2. The same two readings on val_unseen, for the record.
3. val_unseen with the chosen weight, true and shuffled words: summaries, on-policy agreement,
   the true - shuffled gap, the paired difference to the plain planner, and the agreement by
   the teacher's target (:func:`~dgnav.eval.regret.agreement_by_target`).

Run from the folder holding runs/.
"""
import sys

import numpy as np
from eval_pair import print_onpolicy_and_gap, print_paired

from dgnav.eval.frontier import backtrack_ranks, memory_agreement
from dgnav.eval.records import read_records
from dgnav.eval.regret import agreement_by_target
from dgnav.eval.summary import format_summary
from dgnav.stages import evaluate_run

WEIGHTS = tuple(np.round(np.linspace(0, 1, 11), 2))


def readings(name, split):
    """Step 1 / 2: the plain planner's shadow evaluation on ``split``; returns (folder, chosen weight)."""
    summary, folder = evaluate_run("quick", name, split=split, workers=2, progress=False, teacher_shadow=True)
    records = read_records(folder / "records.jsonl")
    print(f"{name} {split} plain: {format_summary(summary)}")
    print("  the way back:", ", ".join(f"{k} {v:g}" for k, v in backtrack_ranks(records).items() if v is not None))
    best, best_all = 0.0, -1.0
    for row in memory_agreement(records, WEIGHTS):
        n = row["on_steps"] + row["off_steps"]
        every = (row["on_route"] * row["on_steps"] + row["off_route"] * row["off_steps"]) / n
        print(f"  w {row['weight']:.1f}: all {every:5.1f}  on route {row['on_route']:5.1f} ({row['on_steps']})"
              f"  off route {row['off_route']:5.1f} ({row['off_steps']})"
              f"  off route, teacher goes back {row['off_route_back']:5.1f} ({row['back_steps']})")
        if every > best_all + 1e-9:
            best, best_all = row["weight"], every
    return folder, best


def main():
    name = sys.argv[1]
    _, w = readings(name, "val_seen")
    print(f"chosen on val_seen: w = {w:g}")
    d_plain, _ = readings(name, "val_unseen")
    if w == 0:
        print("w = 0 is the planner alone: nothing more to evaluate")
        return
    true, d_true = evaluate_run("quick", name, workers=2, progress=False, teacher_shadow=True, frontier_memory=w)
    shuf, d_shuf = evaluate_run("quick", name, shuffle=True, workers=2, progress=False, frontier_memory=w)
    print(f"{name} memory {w:g} true    ", format_summary(true))
    print(f"{name} memory {w:g} shuffled", format_summary(shuf))
    print_onpolicy_and_gap(f"{name} memory {w:g}", d_true, d_shuf)
    print_paired(f"memory {w:g} - plain", d_plain, d_true)
    for row in agreement_by_target(read_records(d_true / "records.jsonl")):
        print(f"  {row['route']:>3} route, teacher to {row['target']:<13}: teacher {row['teacher_share'] or 0:5.1f} %,"
              f" policy {row['policy_share'] or 0:5.1f} %, agreement "
              f"{'-' if row['agreement'] is None else format(row['agreement'], '.1f')} % ({row['steps']})")


if __name__ == "__main__":
    main()
