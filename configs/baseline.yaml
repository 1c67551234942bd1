# ETPNav baseline: geometry-only attention bias (E_sem and E_inst off), fixed gamma.
name: baseline
planner: {preset: baseline}
