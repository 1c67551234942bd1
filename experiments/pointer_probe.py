"""Does the reading recipe's sub-instruction pointer know where the agent is in the instruction?

    python experiments/pointer_probe.py NAME...

The sub-instruction pointer (``PlannerConfig.sub_instruction_pointer``) is trained to point at the
words of the sub-instruction to follow now. As an oracle, the current sub-instruction lifts STOP
agreement from 36 to 80 % (docs/findings.md, "When not to turn"), so a pointer that is right near
the end would be the progress signal the stop decision lacks. Here each planner NAME reads, on the
recorded val_seen rollouts (train houses, paths it was not trained on), one instruction generated
for the rollout's path by the benchmark's generator (so its sub-instructions are known; seed 0).
Printed: the share of steps whose pointer argmax lies in the current sub-instruction, by position
(the first sub-instruction, middle ones, the last); where the wrong ones point (an earlier
sub-instruction or a later one); the same shares when the pointed sub-instruction is read
monotonically (along a rollout, never before the one pointed at the step before: what a pointer
carried forward would give without retraining); the pointer's mass on the last sub-instruction at
the teacher's STOP steps and elsewhere, and its AP as a score for STOP against p(STOP)'s and their
product's. Run from the folder holding runs/ (profile: $DGNAV_PROFILE, default quick).
"""
import sys

import numpy as np
import torch
from feature_probe import PROFILE  # experiments/ is on the path of a script run from it
from stop_probe import average_precision

from dgnav.data.augment import generated_paraphrases
from dgnav.data.store import Benchmark
from dgnav.data.sub_instructions import current_sub_instruction
from dgnav.model.policy import load_planner
from dgnav.run_paths import RunPaths
from dgnav.train.run_models import instruction_encoder, words_lookup
from dgnav.train.stage_a_data import attach_progress, stage_a_samples, sub_instruction_spans
from dgnav.train.step_samples import StepSamples


def clause_mass(pointer: np.ndarray, spans: np.ndarray) -> np.ndarray:
    """The pointer's mass (..., L) summed over each sub-instruction's word pieces: (..., K)."""
    return np.stack([pointer[..., int(a):int(b)].sum(-1) for a, b in spans[:, :2]], -1)


def generated_val(paths: RunPaths) -> tuple[StepSamples, dict]:
    """val_seen rollouts, each with one generated instruction; text -> (K, 3) word-piece spans and at_m."""
    bench = Benchmark(paths.benchmark)
    _, val = stage_a_samples(paths, "R2R_CE", progress=False)
    episodes = [e for e in bench.episodes("R2R_CE", "val_seen")]
    generated = generated_paraphrases(bench, "R2R_CE", episodes, 1, seed=0)
    rollouts = [{**r, "instructions": [generated[r["episode_id"]][0].text]} for r in val.rollouts]
    attach_progress(rollouts, episodes)
    encoder = instruction_encoder(0)
    subs = sub_instruction_spans(encoder, {g.text: [(s.start, s.end, s.at_m) for s in g.sub_instructions]
                                           for gs in generated.values() for g in gs})
    texts = sorted({r["instructions"][0] for r in rollouts})
    return StepSamples(rollouts, dict(zip(texts, words_lookup(paths, 0)(texts))), sub_instructions=subs), subs


@torch.inference_mode()
def probe(model, samples: StepSamples, subs: dict) -> str:
    hits = {"first": [], "middle": [], "last": []}
    held = {"first": [], "middle": [], "last": []}  # the monotonic reading
    early = late = 0
    last_mass, p_stop, is_stop = [], [], []
    for i, r in enumerate(samples.rollouts):
        steps = samples.rollout_steps([i])
        if not steps:
            continue
        inputs, labels = samples.batch(steps)
        out = model(inputs)
        pointer = torch.softmax(out["pointer_logits"], -1).numpy()  # (S, L)
        spans = subs[r["instructions"][0]]
        mass = clause_mass(pointer, spans)  # (S, K)
        furthest = 0
        for row, k in enumerate(steps):
            j = samples.index[k][1]
            cur = current_sub_instruction(spans[:, 2], r["progress_m"][j])
            start, end = int(spans[cur, 0]), int(spans[cur, 1])
            where = "first" if cur == 0 else "last" if cur == len(spans) - 1 else "middle"
            hits[where].append(start <= int(pointer[row].argmax()) < end)
            pointed = int(mass[row].argmax())
            early, late = early + (pointed < cur), late + (pointed > cur)
            furthest = max(furthest, pointed)
            held[where].append(furthest == cur)
            last_mass.append(mass[row, -1])
        p_stop.append(torch.softmax(out["logits"], -1)[:, 0].numpy())
        is_stop.append((labels == 0).numpy())
    last_mass, p_stop, is_stop = np.asarray(last_mass), np.concatenate(p_stop), np.concatenate(is_stop)
    parts = [f"{k} {100 * np.mean(v):.1f} % ({len(v)})" for k, v in hits.items() if v]
    kept = [f"{k} {100 * np.mean(v):.1f} %" for k, v in held.items() if v]
    return (f"pointer argmax in the current sub-instruction: {', '.join(parts)}; the clause with most mass is "
            f"an earlier one at {early}, a later one at {late} steps; read monotonically: {', '.join(kept)}; "
            f"mass on the last one at "
            f"STOP steps {last_mass[is_stop].mean():.2f}, elsewhere {last_mass[~is_stop].mean():.2f}; "
            f"STOP AP of that mass {average_precision(last_mass, is_stop):.3f}, of p(STOP) "
            f"{average_precision(p_stop, is_stop):.3f}, of their product "
            f"{average_precision(p_stop * last_mass, is_stop):.3f} "
            f"({int(is_stop.sum())} STOPs of {len(is_stop)} steps)")


def main():
    paths = RunPaths(PROFILE)
    samples, subs = generated_val(paths)
    for name in sys.argv[1:] or ["dgnav_reading"]:
        model = load_planner(paths.planner_dir(name) / "planner.pt").eval()
        if model.pointer is None:
            print(f"{name}: no sub-instruction pointer")
            continue
        print(f"{name}: {probe(model, samples, subs)}", flush=True)


if __name__ == "__main__":
    main()
