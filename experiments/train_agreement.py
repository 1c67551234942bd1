"""Off-policy teacher agreement of planners on the Stage A rollouts they were trained on.

    python experiments/train_agreement.py NAME [NAME ...]

For each planner: agreement with the teacher (argmax == label) on the quick profile's Stage A
*train* rollouts (each with its path's first instruction, the benchmark's own) and on its val_seen
rollouts, with the true words and with the words shuffled across rollouts, per step bucket
(:func:`dgnav.eval.agreement.teacher_agreement`). A planner that agrees as often on its training
states as on new ones is not overfitting them. Run from the folder holding runs/.
"""
import sys

from dgnav.eval.agreement import teacher_agreement, with_shuffled_words
from dgnav.model.policy import load_planner
from dgnav.run_paths import RunPaths
from dgnav.train.stage_a_data import stage_a_samples


def main():
    paths = RunPaths("quick")
    for name in sys.argv[1:]:
        planner = load_planner(paths.planner(name))
        train, val = stage_a_samples(paths, "R2R_CE", progress=False, text_layer=planner.config.text_layer)
        for split, samples in (("train", train), ("val_seen", val)):
            true = teacher_agreement(planner, samples)
            shuffled = teacher_agreement(planner, with_shuffled_words(samples, 0))
            print(f"{name} {split}: agreement true / shuffled words")
            for key, row in true.items():
                print(f"  {key:<14}{row['agreement']:6.1f} / {shuffled[key]['agreement']:5.1f} %"
                      f"  ({row['steps']} steps)")


if __name__ == "__main__":
    main()
