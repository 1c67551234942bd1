"""Would knowing the stop clause's landmark tell where to stop? An oracle rule on teacher routes.

    python experiments/landmark_stop.py [NAME...]

On one teacher rollout per quick val_unseen path (recorded once, as ``experiments/unseen_agreement.py``
does), the instruction's stop sentence (its last sentence with "stop" or "wait") names an object
("... next to the grey armchair": a colour and a category of :mod:`dgnav.sim.semantics`) or a room
("... once you are in the open hall"). The rule reads the house itself, no pixels: STOP at the first
step where an object of that category and colour stands within R m of the agent (for a room: the
first step inside a room of that type). Printed for R = 1.5-4 m: the share of rollouts where the
first step it stops at lies within 3 m (geodesic) of the goal, a success (and of those, at the
teacher's own STOP step), farther, or where it never stops; beside it each planner NAME's argmax
rule and p(STOP) >= 0.5 on the same rollouts (``experiments/stop_probe.py``). A rule far above the
planners says that recognising the named landmark near the agent is what the stop decision lacks.
Run from the folder holding runs/.
"""
import re
import sys

import numpy as np
import torch
from feature_probe import PROFILE, unseen_samples  # experiments/ is on the path of a script run from it

from dgnav.data.instructions import ROOM_WORDS
from dgnav.data.store import Benchmark
from dgnav.data.sub_instructions import along_path_m
from dgnav.model.policy import load_planner
from dgnav.run_paths import RunPaths
from dgnav.sim.semantics import COLORS, OBJECT_CATEGORIES, ROOM_TYPES

RADII_M = (1.5, 2.0, 2.5, 3.0, 4.0)
SUCCESS_M = 3.0
LANDMARK_M = 2.0  # the landmark radius of the combined rule
SLACKS_M = (3.0, 5.0, 8.0)  # the combined rule's progress: at most this far from the reference path's end
ROOM_NAMES = {ROOM_WORDS.get(t, t): t for t in ROOM_TYPES}  # the instruction's word -> room type


def stop_target(text: str):
    """("object", category, colour) or ("room", room type) named by the stop sentence, else None."""
    sentences = [x for x in re.split(r"(?<=[.!?])\s+", text) if re.search(r"\b(stop|wait)\b", x, re.I)]
    if not sentences:
        return None
    last = sentences[-1].lower()
    stop_part = last[re.search(r"\b(stop|wait)\b", last).start():]
    for colour in COLORS:
        for category in OBJECT_CATEGORIES:
            if re.search(rf"\b{colour} {category}\b", stop_part):
                return "object", category, colour
    for word, room in sorted(ROOM_NAMES.items(), key=lambda kv: -len(kv[0])):
        if re.search(rf"\b{word}\b", stop_part):
            return "room", room
    return None


def fires(spec, target, xy: np.ndarray, radius_m: float) -> bool:
    if target[0] == "object":
        return any(o.category == target[1] and o.color == target[2]
                   and np.hypot(o.position[0] - xy[0], o.position[1] - xy[1]) <= radius_m for o in spec.objects)
    return any(r.room_type == target[1] and r.rect.x0 <= xy[0] <= r.rect.x1 and r.rect.y0 <= xy[1] <= r.rect.y1
               for r in spec.rooms)


def outcome(stop_flags: np.ndarray, stop_step: int, near: np.ndarray) -> str:
    """"success" if the first step a rule stops at is within 3 m of the goal (``near``), "exact" too
    when it is the teacher's STOP step, else "early" / "late"; "never" if it does not stop."""
    hits = np.flatnonzero(stop_flags)
    if not len(hits):
        return "never"
    if near[hits[0]]:
        return "exact" if hits[0] == stop_step else "success"
    return "early" if hits[0] < stop_step else "late"


def shares(outcomes: list[str]) -> str:
    n = len(outcomes)
    ok = outcomes.count("exact") + outcomes.count("success")
    return (f"within 3 m {100 * ok / n:.1f} (at the teacher's STOP {100 * outcomes.count('exact') / n:.1f}), "
            f"farther {100 * outcomes.count('early') / n:.1f}, never {100 * outcomes.count('never') / n:.1f}")


@torch.inference_mode()
def planner_flags(model, samples, r: int):
    """(argmax STOP per step, p(STOP) per step) of rollout r."""
    x, _ = samples.rollout_batch([r])
    logits = model(x)["logits"]
    return (logits.argmax(-1) == 0).numpy(), torch.softmax(logits, -1)[:, 0].numpy()


def main():
    paths = RunPaths(PROFILE)
    bench = Benchmark(paths.benchmark)
    episodes = {str(e.episode_id): e for e in bench.episodes("R2R_CE", "val_unseen")}
    samples = unseen_samples(paths)
    models = {name: load_planner(paths.planner(name)) for name in sys.argv[1:]}
    kinds, rule, plans = {"object": 0, "room": 0, None: 0}, {r: [] for r in RADII_M}, {}
    progress_rule = {(k, m): [] for k in ("progress", "landmark and progress") for m in SLACKS_M}
    for i, rollout in enumerate(samples.rollouts):
        records = rollout["records"]
        stop_step = next((j for j, rec in enumerate(records) if rec.label == 0), None)
        target = stop_target(rollout["instructions"][0])
        kinds[target[0] if target else None] += 1
        if stop_step is None or target is None:
            continue
        episode = episodes[rollout["episode_ids"][0]]
        spec, navmesh = bench.scene(episode.scene_id), bench.navmesh(episode.scene_id)
        xy = np.array([rec.position_xy for rec in records], float)
        near = np.array([navmesh.distance_to_goal(p, episode.goal_xy) <= SUCCESS_M for p in xy])
        landmark = {radius: np.array([fires(spec, target, p, radius) for p in xy]) for radius in RADII_M}
        for radius in RADII_M:
            rule[radius].append(outcome(landmark[radius], stop_step, near))
        ref = episode.reference_path_xy
        left_m = along_path_m(ref, ref[-1]) - np.array([along_path_m(ref, p) for p in xy])  # to the path's end
        for slack in SLACKS_M:
            progress_rule[("progress", slack)].append(outcome(left_m <= slack, stop_step, near))
            progress_rule[("landmark and progress", slack)].append(
                outcome(landmark[LANDMARK_M] & (left_m <= slack), stop_step, near))
        for name, model in models.items():
            argmax, p_stop = planner_flags(model, samples, i)
            plans.setdefault(name, ([], []))
            plans[name][0].append(outcome(argmax, stop_step, near))
            plans[name][1].append(outcome(p_stop >= 0.5, stop_step, near))
    n = len(rule[RADII_M[0]])
    print(f"{len(samples.rollouts)} val_unseen teacher rollouts; stop sentence names an object in {kinds['object']}, "
          f"a room in {kinds['room']}, neither in {kinds[None]}; {n} scored (share of rollouts, %)")
    for radius in RADII_M:
        print(f"  landmark rule, within {radius:.1f} m: {shares(rule[radius])}")
    for (kind, slack), outcomes in progress_rule.items():
        label = kind if kind == "progress" else f"landmark within {LANDMARK_M:.1f} m and progress"
        print(f"  {label}, at most {slack:.0f} m of the path left: {shares(outcomes)}")
    for name, (argmax, thresholded) in plans.items():
        print(f"  {name} argmax: {shares(argmax)};  p(STOP) >= 0.5: {shares(thresholded)}")


if __name__ == "__main__":
    main()
