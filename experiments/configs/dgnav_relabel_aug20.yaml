# configs/dgnav_relabel.yaml on twice the training paths (train.augment_paths: 20, dgnav.data.augment_paths):
# the recipe that reads the words best on the quick profile (docs/findings.md, "Relabelled goals on twice
# the paths"). Quick val_unseen, training seeds 0 / 1 / 2: SR 21.7 / 24.6 / 26.3 % (mean 24.2) with shuffled
# gaps +15.4 / +19.2 / +22.1 (configs/dgnav.yaml: 11.7 / 20.0 / 15.4 %, +7.5 / +10.4 / +10.8). Not the
# notebooks' recipe: on 2 CPU cores its first run records 720 more paths (12 min) and relabels both
# collections (25 min), and every run trains ~65 min (52k steps, 1539 updates an epoch); later seeds
# reuse the recorded rollouts and relabels. Here, not in configs/ (the configs the notebooks train):
#   dgnav train --profile quick --config experiments/configs/dgnav_relabel_aug20.yaml --workers 2 [--seed S]
name: dgnav_relabel_aug20
planner: {preset: dgnav, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
