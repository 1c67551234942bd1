# configs/dgnav_reading.yaml with the planner issue's leads 2 and 5 fixed on the planner side
# (PlannerConfig.metric_positions): distances / 3 m instead of / 30 m, and no bearing for the
# agent's own place (recorded, that bearing is minus the absolute world heading). Offline, one
# epoch, on val_unseen teacher rollouts this raised agreement by +7.7 / +11.8 points (seeds 0 / 1;
# docs/findings.md, "The planner issue's leads, checked offline"). The recorded data is the same.
name: dgnav_reading_metric
planner: {preset: dgnav, sub_instruction_pointer: true, metric_positions: true, hidden: 128, graph_layers: 2, text_layers: 1, pano_layers: 1}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
