"""Benchmark data: VLN-CE episode files, coordinates, instructions, the benchmark builder.

Nothing in this package imports torch or model code.
"""
