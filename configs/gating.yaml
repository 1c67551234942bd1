# Table VI: DGNav + node gating.
name: gating
planner: {preset: dgnav, node_gating: true}
