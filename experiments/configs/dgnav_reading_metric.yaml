# configs/dgnav_reading.yaml with the planner issue's leads 2 and 5 fixed on the planner side
# (PlannerConfig.metric_positions): distances / 3 m instead of / 30 m, and no bearing for the
# agent's own place (recorded, that bearing is minus the absolute world heading). Offline, one
# epoch, on val_unseen teacher rollouts this raised agreement by +7.7 / +11.8 points (seeds 0 / 1;
# docs/findings.md, "The planner issue's leads, checked offline"). The recorded data is the same.
# Trained to SR on benchmark version 2 (2026-12-23), paired with configs/dgnav_reading.yaml: seed 0
# 21.25 against 20.42 % (+0.83 [-4.58, +6.25]), seed 1 22.08 against 23.33 % (-1.25 [-7.08, +4.58]);
# not adopted (docs/findings.md, "Metre-scale positions trained to SR").
name: dgnav_reading_metric
planner: {preset: dgnav, sub_instruction_pointer: true, metric_positions: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
