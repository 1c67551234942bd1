"""How much SR the stop decision holds: a trained planner with other rules for when to stop.

    python experiments/stop_rules.py NAME [--split val_seen] [MODE...]

Evaluates planner NAME on every quick episode of the split (default val_unseen; in this process,
gamma fixed at 0.5 m) with its STOP decision replaced; where to go stays the planner's choice (its
best ghost), and on STOP the agent still walks to the visited node with the highest stored p(STOP)
(ETPNav's rule, docs/design.md 2.1):

* ``oracle``: STOP exactly when the agent is within the success radius (3 m, geodesic) of the goal,
  and never elsewhere. SR is then the share of episodes whose route comes within 3 m of the goal:
  what perfect stopping would give this route-finder.
* ``no_early``: STOP is masked while the agent is farther than 3 m from the goal; within 3 m the
  planner decides as it does. It tells whether the episodes that stop short on the route
  (``experiments/failure_anatomy.py``) would reach the goal if they went on.
* ``p>=T`` (e.g. ``p>=0.6``): STOP when the planner's p(STOP) is at least T, not when STOP merely
  scores highest (no oracle: a rule whose T is chosen on val_seen can be tested on val_unseen).

Beside each, the plain evaluation of the same planner (``evaluate_run``'s default folder) and the
paired SR difference over paths. Records go to ``runs/quick/eval/NAME/R2R_CE_<split>_stop_<mode>``.
Run from the folder holding runs/.
"""
import sys

import numpy as np

import dgnav.eval.evaluate as evaluate_module
from dgnav.eval.records import read_records
from dgnav.eval.summary import compare_runs, format_summary
from dgnav.stages import evaluate_run

SUCCESS_M = 3.0


class StopRule:
    """A :class:`~dgnav.agent.policies.PlannerPolicy` whose STOP follows ``mode`` (module doc)."""

    def __init__(self, policy, navmesh, goal_xy, mode: str):
        self.policy, self.navmesh, self.goal_xy, self.mode = policy, navmesh, goal_xy, mode
        self.threshold = float(mode[3:]) if mode.startswith("p>=") else None

    def __getattr__(self, name):  # on_visit, needs_observation, step_info, ... are the planner policy's
        return getattr(self.policy, name)

    def decide(self, graph, current, position, heading_rad, observation=None):
        record = self.policy._record(graph, current, position, heading_rad)
        probs = self.policy.scores(record).copy()
        has_ghosts = probs[1 + record.num_visited:].sum() > 0
        if self.threshold is not None:
            stop_p = float(probs[0])
            if stop_p >= self.threshold or not has_ghosts:
                probs[:] = 0.0
                probs[0] = 1.0
            else:
                probs[0] = 0.0
            ghost, _ = self.policy._choose(record, probs)
            return ghost, stop_p  # the planner's own p(STOP) is stored for the best-node rule
        near = self.navmesh.distance_to_goal(position, self.goal_xy) <= SUCCESS_M
        if (self.mode == "oracle" and near) or not has_ghosts:
            probs[:] = 0.0
            probs[0] = 1.0
        elif self.mode == "oracle" or not near:
            probs[0] = 0.0
        return self.policy._choose(record, probs)


def with_stop_rule(mode: str):
    original = evaluate_module.episode_policy

    def episode_policy(config, models, bench, episode, words, rng, keep_maps=False):
        policy = original(config, models, bench, episode, words, rng, keep_maps)
        return StopRule(policy, bench.navmesh(episode.scene_id), episode.goal_xy, mode)

    return original, episode_policy


def main():
    args = sys.argv[1:]
    split = "val_unseen"
    if "--split" in args:
        k = args.index("--split")
        split = args[k + 1]
        del args[k:k + 2]
    name, modes = args[0], args[1:] or ["oracle", "no_early"]
    plain, d_plain = evaluate_run("quick", name, split=split, workers=2, progress=False)
    print(f"{name} plain:    {format_summary(plain)}")
    base = read_records(d_plain / "records.jsonl")
    for mode in modes:
        original, patched = with_stop_rule(mode)
        evaluate_module.episode_policy = patched
        try:
            summary, folder = evaluate_run("quick", name, split=split, workers=1, progress=False,
                                           tag=f"R2R_CE_{split}_stop_{mode.replace('>=', 'ge')}")
        finally:
            evaluate_module.episode_policy = original
        records = read_records(folder / "records.jsonl")
        c = compare_runs(base, records)["SR"]
        steps = np.mean([r["planning_steps"] for r in records])
        print(f"{name} {mode:<9} {format_summary(summary)}; planning steps {steps:.1f}; "
              f"SR - plain {c['diff']:+.2f} [{c['low']:+.2f}, {c['high']:+.2f}] p {c['p_value']:.4f}", flush=True)


if __name__ == "__main__":
    main()
