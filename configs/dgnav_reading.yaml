# DGNav with the recipe that makes the planner read the words on the quick profile (docs/findings.md,
# "A quarter-size planner reads the words in 17.5 minutes", beyond the paper): the sub-instruction
# pointer, per-update cosine decay after 100 warm-up updates, every Stage A train step relabelled once
# for another goal (dgnav.train.relabel) and twice the training paths (train.augment_paths: 20), on the
# default planner (hidden 128; 2 graph, 1 text, 1 panorama layers; 1.18M parameters with the pointer; the other configs'
# planners had the preset "medium", 8.3M, until 2026-12-23). Quick val_unseen (benchmark version 2),
# training seeds 0 / 1 / 2: SR 20.42 / 23.33 / 25.83 %; held-out test 13.33 / 16.25 / 14.17 %, each
# +9.6 to +12.5 over its shuffled words (on version 1: 23.3 / 24.2 / 23.3 %). On 2 CPU
# cores it trains ~20 min a seed (3 epochs of 1535 updates), after a first run's recording of the 720
# augmented paths (~7 min) and relabelling of both collections (~8 min) that later runs reuse.
name: dgnav_reading
planner: {preset: dgnav, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
