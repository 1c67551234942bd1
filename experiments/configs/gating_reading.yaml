# Table VI on the planner that reads: DGNav + node gating, trained with the reading recipe of
# configs/dgnav_reading.yaml, everything else equal. With gating_dropout_reading and
# gating_anneal_reading it reruns Table VI against dgnav_reading at three seeds (docs/findings.md,
# fourteenth session of 2026-12-25).
name: gating_reading
planner: {preset: dgnav, node_gating: true, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
