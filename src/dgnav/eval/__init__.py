"""Evaluation: VLN-CE metrics (pure numpy), evaluation runner, statistics."""
