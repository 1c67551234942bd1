"""Training: pretraining (waypoint predictor, view encoder), Stage A data and training, Stage B (DAgger),
the resumable loop."""
