"""Figures drawn from saved scene specs and records (matplotlib, Open3D)."""
