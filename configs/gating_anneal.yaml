# Table VI: DGNav + node gating + geometric annealing (dropout rising to 0.3 over training).
name: gating_anneal
planner: {preset: dgnav, node_gating: true, geo_dropout_p: 0.3}
train: {geo_anneal: true}
