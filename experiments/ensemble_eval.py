"""An ensemble of trained planners on the 240 quick val_unseen episodes, true and shuffled words.

    python experiments/ensemble_eval.py TAG NAME NAME ...

The members (planners of runs/quick/planners/, trained on the same view encoder and word
features) score each step; the ensemble chooses by the mean of their log-probabilities over
[STOP, ghosts] (a product of experts, renormalised). Prints the summaries, the on-policy
teacher agreement and the paired true - shuffled SR difference, like eval_pair.py. The
evaluations go to runs/quick/eval/ens_TAG/.
"""
import sys
from dataclasses import dataclass

import torch
from eval_pair import print_onpolicy_and_gap  # experiments/ is on sys.path when run as a script

from dgnav.eval.evaluate import EvalConfig, Models, evaluate_parallel
from dgnav.eval.summary import format_summary
from dgnav.mapping.adaptive import GammaConfig
from dgnav.run_paths import RunPaths
from dgnav.stages import eval_tag
from dgnav.train.run_models import ModelSpec, _checkpoint, words_lookup


class PlannerEnsemble(torch.nn.Module):
    """Mean log-probability of several planners: logits_ens = (1/M) sum_m log softmax(logits_m)."""

    def __init__(self, planners):
        super().__init__()
        layers = {p.config.text_layer for p in planners}
        if len(layers) != 1:
            raise ValueError(f"the members read different word features (text_layer {sorted(layers)})")
        self.members = torch.nn.ModuleList(planners)
        self.config = planners[0].config

    def forward(self, x, return_maps=False, cache=None):
        outs = [m(x, return_maps, None if cache is None else cache.setdefault(i, {}))
                for i, m in enumerate(self.members)]
        log_p = torch.stack([o["logits"].log_softmax(-1) for o in outs]).mean(0)  # (B, N); -inf off choosable
        return {"logits": log_p, **({"maps": outs[0]["maps"]} if return_maps else {})}


@dataclass(frozen=True)
class EnsembleSpec:
    names: tuple

    def fingerprint(self) -> dict:
        return {n: ModelSpec("quick", planner_name=n).fingerprint() for n in self.names}

    def __call__(self):
        paths = RunPaths("quick")
        base = ModelSpec("quick", planner_name=self.names[0])()
        planners = [_checkpoint("planner", str(paths.planner(n)), ModelSpec("quick", planner_name=n).fingerprint()
                                ["planner"]) for n in self.names]
        ensemble = PlannerEnsemble(planners).eval()
        return Models(base.waypoints_for, base.view_encoder, ensemble, words_lookup(paths, ensemble.config.text_layer))


def main():
    tag, names = sys.argv[1], tuple(sys.argv[2:])
    spec, paths = EnsembleSpec(names), RunPaths("quick")
    dirs = {}
    for shuffle in (False, True):
        config = EvalConfig(shuffle_instructions=shuffle, teacher_shadow=not shuffle)
        out = paths.eval_dir(f"ens_{tag}", eval_tag("R2R_CE", "val_unseen", GammaConfig(), shuffle=shuffle,
                                                     teacher_shadow=not shuffle))
        summary = evaluate_parallel(paths.benchmark, out, config, spec, workers=2, progress=False,
                                    fingerprint=spec.fingerprint())
        print(f"ens_{tag} {'shuffled' if shuffle else 'true    '}", format_summary(summary), flush=True)
        dirs[shuffle] = out
    print_onpolicy_and_gap(f"ens_{tag}", dirs[False], dirs[True])


if __name__ == "__main__":
    main()
