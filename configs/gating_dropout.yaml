# Table VI: DGNav + node gating + geometric dropout (p = 0.3).
name: gating_dropout
planner: {preset: dgnav, node_gating: true, geo_dropout_p: 0.3}
