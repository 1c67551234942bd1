# experiments/configs/dgnav_relabel.yaml on twice the training paths (train.augment_paths: 20,
# dgnav.data.augment_paths; docs/findings.md, "Relabelled goals on twice the paths"). Quick val_unseen,
# training seeds 0 / 1 / 2 on data since lost: SR 21.7 / 24.6 / 26.3 % (mean 24.2) with shuffled gaps
# +15.4 / +19.2 / +22.1 (configs/dgnav.yaml: 11.7 / 20.0 / 15.4 %, +7.5 / +10.4 / +10.8). On 2 CPU cores
# every run trains 65-100 min (~52k steps, 1535-1539 updates an epoch, 0.85-1.3 s an update by the
# machine), after the recording and relabelling it shares with configs/dgnav_reading.yaml, which is this
# recipe on a quarter-size planner, and trains in ~17.5 min:
#   dgnav train --profile quick --config experiments/configs/dgnav_relabel_aug20.yaml --workers 2 [--seed S]
name: dgnav_relabel_aug20
planner: {preset: medium, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
