# Table V on the planner that reads: E_inst only (E_sem off), trained with the reading recipe of
# configs/dgnav_reading.yaml, everything else equal. With baseline_reading (both off) and
# dgnav_reading (both on) it completes Table V's four rows at three seeds (docs/findings.md,
# thirteenth session of 2026-12-25).
name: einst_reading
planner: {preset: dgnav, use_esem: false, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
