# experiments/configs/dgnav_relabel_aug20.yaml cut to one epoch (1535-1539 updates, by the draw of
# the data, with the same per-update cosine decay): the full-size recipe at about the notebooks'
# budget of 20 minutes a training run on 2 CPU cores, once the recording and relabelling it shares
# with dgnav_relabel_aug20 are done (docs/findings.md, "Relabelled goals on twice the paths").
#   dgnav train --profile quick --config experiments/configs/dgnav_relabel_aug20_e1.yaml --workers 2 [--seed S]
name: dgnav_relabel_aug20_e1
planner: {preset: medium, sub_instruction_pointer: true}
train: {epochs: 1, pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
