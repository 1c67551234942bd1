# The ETPNav baseline (geometry-only attention bias: E_sem and E_inst off) trained with the reading
# recipe of configs/dgnav_reading.yaml, everything else equal: does DGNav's edge fusion beat ETPNav's
# geometric bias on a planner that reads? (docs/findings.md, twelfth session of 2026-12-25).
name: baseline_reading
planner: {preset: baseline, sub_instruction_pointer: true}
train: {pointer_weight: 0.25, lr_schedule: update, warmup_updates: 100, relabel_share: 1.0, augment_paths: 20}
