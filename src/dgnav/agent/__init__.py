"""The agent side: low-level controller, geodesic teacher, the per-episode map-agent loop."""
