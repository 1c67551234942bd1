# DGNav with the training recipe that made the planner read the words best on the quick profile
# (docs/findings.md): the sub-instruction pointer, per-update cosine decay after 100 warm-up updates,
# and every Stage A train step relabelled once for another goal (dgnav.train.relabel). On the rebuilt
# quick data its training seeds 0 / 1 / 2 gave SR 18.8 / 14.6 / 15.0 % with shuffled gaps +12.1 / +8.8 /
# +4.6, the plain configs/dgnav.yaml's 11.7 / 20.0 / 15.4 % with +7.5 / +10.4 / +10.8 (docs/findings.md).
name: dgnav_relabel
planner: {preset: medium, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0}
