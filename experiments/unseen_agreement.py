"""Off-policy teacher agreement of planners on teacher rollouts in the val_unseen houses.

    python experiments/unseen_agreement.py NAME...

Records (once, into runs/quick/rollouts/R2R_CE/seed0/val_unseen) one teacher rollout per
val_unseen path as Stage A records its val_seen rollouts, pairs each with every instruction of its
path, and prints each planner's agreement with the teacher there (all steps, moves that go back,
STOP, each step 0-4 and the later ones pooled, the first two steps by the first clause's turn),
true and shuffled words, next to its agreement on Stage A's val_seen rollouts (the train houses),
and the first-turn rule's (no learning: the farthest ghost in the turn's sector) at the first step.
Run from the folder holding runs/.
"""
import sys
from dataclasses import replace

from dgnav.eval.agreement import teacher_agreement, turn_rule_agreement, with_shuffled_words
from dgnav.model.policy import load_planner
from dgnav.run_paths import RunPaths
from dgnav.train.offline import collect_rollouts, load_rollouts, one_per_instruction
from dgnav.train.run_models import words_lookup
from dgnav.train.stage_a_data import stage_a_configs, stage_a_samples
from dgnav.train.step_samples import StepSamples


def main():
    paths = RunPaths("quick")
    cfg = replace(stage_a_configs("quick")["val_seen"], split="val_unseen")
    shards = collect_rollouts(paths.benchmark, paths.rollouts("R2R_CE", "val_unseen"), paths.predictor,
                              paths.view_encoder, cfg, workers=2, progress=False)
    unseen = one_per_instruction(load_rollouts(shards))
    texts = {t for r in unseen for t in r["instructions"]}
    texts = sorted(texts)
    words = dict(zip(texts, words_lookup(paths, 0)(texts)))
    samples = {"val_unseen": StepSamples(unseen, words)}
    _, samples["val_seen"] = stage_a_samples(paths, "R2R_CE", progress=False)
    for split, s in samples.items():
        print("first-turn rule", split, {k: f"{v['agreement']:.1f} ({v['steps']})"
                                         for k, v in turn_rule_agreement(s).items()}, flush=True)
    for name in sys.argv[1:]:
        planner = load_planner(paths.planner(name))
        for split, s in samples.items():
            for words_kind, ss in (("true", s), ("shuffled", with_shuffled_words(s, 0))):
                a = teacher_agreement(planner, ss)
                row = {k: f"{v['agreement']:.1f} ({v['steps']})" for k, v in a.items() if k != "move_new"}
                print(name, split, words_kind, row, flush=True)


if __name__ == "__main__":
    main()
