"""Training: checkpoints, the waypoint predictor, (later) the planner and DAgger loop."""
