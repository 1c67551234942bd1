# Table VI on the planner that reads: DGNav + node gating + geometric annealing (dropout rising to
# 0.3 over training), trained with the reading recipe of configs/dgnav_reading.yaml, everything
# else equal (see gating_reading.yaml).
name: gating_anneal_reading
planner: {preset: dgnav, node_gating: true, geo_dropout_p: 0.3, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20, geo_anneal: true}
