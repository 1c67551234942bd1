"""Train a planner on Stage A plus relabelled states (``experiments/relabel_goals.py``).

    python experiments/train_relabel.py CONFIG.yaml RELABELS.pt [--share F] [--seed K]

Each relabelled sample is one recorded train step with a new instruction and the teacher's
label for that instruction's goal; it reads the step's panoramas from its source rollout.
A share ``F`` of them (at random, default 0.5) join the train split. Mini-batches hold
``rollouts_per_batch`` units: a unit is one Stage A rollout or a pack of 8 relabelled samples
(each with its own words), so a batch stays about the size the recipe's batches are.
Everything else is ``dgnav.stages.train_run``; the planner folder is the config's name.
"""
import argparse

import numpy as np
import torch

import dgnav.stages as stages
import dgnav.train.planner as planner_mod
from dgnav.model.batch import StepRecord
from dgnav.train.pipeline import RunPaths, _instruction_encoder, words_lookup

PACK = 8


def extend(train, relabels, text_layer: int, pointer: bool):
    """A StepSamples with ``train``'s rollouts (all their instruction options) and the relabelled
    samples as one-step rollouts; returns (samples, units)."""
    rollouts = [{**r, "instructions": list(texts)} for r, texts in zip(train.rollouts, train.texts)]
    words = {t: w for ts, ws in zip(train.texts, train.options) for t, w in zip(ts, ws)}
    new_texts = sorted({s["text"] for s in relabels} - set(words))
    words |= dict(zip(new_texts, words_lookup(RunPaths("quick"), text_layer)(new_texts)))
    subs = dict(train.sub_instructions)
    encoder = _instruction_encoder(text_layer) if pointer else None
    first = len(rollouts)
    for n, s in enumerate(relabels):
        src = train.rollouts[s["rollout"]]
        rec = src["records"][s["step"]]
        rollouts.append({"episode_id": f"{src['episode_id']}#relabel{n}", "instructions": [s["text"]],
                         "views": src["views"][:rec.num_visited], "progress_m": [s["progress_m"]],
                         "records": [StepRecord(rec.num_visited, list(rec.ghost_ids), rec.ghost_sources,
                                                rec.pos_features, rec.dist_m, int(s["label"]), rec.position_xy)]})
        if encoder is not None and s["text"] not in subs:
            spans = encoder.token_spans(s["text"], [(a, b) for a, b, _ in s["subs"]])
            subs[s["text"]] = np.concatenate([spans, [[at] for _, _, at in s["subs"]]], axis=1)
    samples = planner_mod.StepSamples(rollouts, words, sub_instructions=subs if pointer else None)
    order = np.random.default_rng(0).permutation(np.arange(first, len(rollouts)))
    units = [[i] for i in range(first)] + [order[k:k + PACK].tolist() for k in range(0, len(order), PACK)]
    return samples, units


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("relabels")
    ap.add_argument("--share", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=None)
    args = ap.parse_args()
    relabels = torch.load(args.relabels, weights_only=False)
    keep = np.random.default_rng(1).random(len(relabels)) < args.share
    relabels = [s for s, k in zip(relabels, keep) if k]
    state = {}
    original_samples, original_fit = stages.stage_a_samples, planner_mod.fit

    def samples_with_relabels(paths, dataset, workers, seed, progress, text_layer=0, paraphrases=0, mirror=False,
                              sub_instructions=False):
        train, val = original_samples(paths, dataset, workers, seed, progress, text_layer, paraphrases, mirror,
                                      sub_instructions)
        train, state["units"] = extend(train, relabels, text_layer, sub_instructions)
        print(f"+ {len(relabels)} relabelled steps in {len(state['units']) - len(train.rollouts) + len(relabels)} "
              f"packs; {len(train)} train steps", flush=True)
        return train, val

    def fit_over_units(model, n_samples, batch_loss, evaluate, out_dir, spec, progress=True, describe_batch=None,
                       **kw):
        units = state["units"]

        def expand(unit_ids):
            return [i for u in unit_ids for i in units[int(u)]]

        return original_fit(model, len(units), lambda u: batch_loss(expand(u)), evaluate, out_dir, spec, progress,
                            describe_batch=lambda u: describe_batch(expand(u)), **kw)

    stages.stage_a_samples, planner_mod.fit = samples_with_relabels, fit_over_units
    print(stages.train_run("quick", args.config, workers=2, progress=True, seed=args.seed), flush=True)


if __name__ == "__main__":
    main()
