"""A planner on the 240 quick val_unseen episodes with true and shuffled instructions.

    python experiments/eval_pair.py NAME

Prints both summaries, the on-policy teacher agreement (the planner's own choices against the
teacher shadow's), the paired true - shuffled SR difference and, for NAME other than dgnav, the
paired difference to the dgnav planner of the same run folder where that one is trained. Run from
the folder holding runs/.
"""
import sys

from dgnav.eval.records import read_records
from dgnav.eval.summary import compare_runs, format_summary
from dgnav.run_paths import RunPaths
from dgnav.stages import evaluate_run


def print_paired(label, d_a, d_b):
    """The paired SR difference b - a of two evaluation folders on the same episodes."""
    c = compare_runs(read_records(d_a / "records.jsonl"), read_records(d_b / "records.jsonl"))["SR"]
    print(f"{label}: SR {c['diff']:+.2f} [{c['low']:+.2f}, {c['high']:+.2f}] p {c['p_value']:.4f}")


def print_onpolicy_and_gap(name, d_true, d_shuf):
    """The on-policy teacher agreement of a teacher-shadow evaluation and the true - shuffled SR gap."""
    own = [s["choice"] == s["teacher"] for r in read_records(d_true / "records.jsonl") for s in r["shadow"]]
    print(f"{name} on-policy agreement {100 * sum(own) / len(own):.1f} % of {len(own)} decisions")
    print_paired("true - shuffled", d_shuf, d_true)


def main():
    name = sys.argv[1]
    true, d_true = evaluate_run("quick", name, workers=2, progress=False, teacher_shadow=True)
    shuf, d_shuf = evaluate_run("quick", name, shuffle=True, workers=2, progress=False)
    print(name, "true    ", format_summary(true))
    print(name, "shuffled", format_summary(shuf))
    print_onpolicy_and_gap(name, d_true, d_shuf)
    if name == "dgnav":
        return
    if not (RunPaths("quick").planner_dir("dgnav") / "planner.pt").exists():
        print(f"{name} - dgnav: not paired, runs/quick/planners/dgnav is not trained")
        return
    _, d_ref = evaluate_run("quick", "dgnav", workers=2, progress=False, teacher_shadow=True)
    print_paired(f"{name} - dgnav", d_ref, d_true)


if __name__ == "__main__":
    main()
