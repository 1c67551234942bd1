"""SR when the teacher's choice is executed at each decision with probability Q (teacher_mix).

    python experiments/mix_curve.py NAME|random Q [Q ...]

Prints per Q the share of executed decisions that were the teacher's, the share of the policy's
own choices that agreed with it, and the summary.
"""
import sys

import numpy as np

from dgnav.eval.records import read_records
from dgnav.eval.summary import format_summary
from dgnav.stages import evaluate_run


def main():
    name, qs = sys.argv[1], [float(q) for q in sys.argv[2:]]
    policy = "random" if name == "random" else "planner"
    for q in qs:
        summary, out = evaluate_run("quick", name, policy, workers=2, progress=False, teacher_shadow=True,
                                    teacher_mix=q)
        recs = read_records(out / "records.jsonl")
        executed = [a == s["teacher"] for r in recs for a, s in zip(r["actions"], r["shadow"])]
        own = [s["choice"] == s["teacher"] for r in recs for s in r["shadow"]]
        print(f"{name} q {q:.2f}: executed agreement {100 * np.mean(executed):.1f} % "
              f"(own choice {100 * np.mean(own):.1f} %), {len(executed)} decisions; {format_summary(summary)}",
              flush=True)


if __name__ == "__main__":
    main()
