# DGNav with the training recipe that made the planner read the words best on the quick profile
# (docs/findings.md): the sub-instruction pointer, per-update cosine decay after 100 warm-up updates,
# and every Stage A train step relabelled once for another goal (dgnav.train.relabel).
name: dgnav_relabel
planner: {preset: dgnav, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0}
