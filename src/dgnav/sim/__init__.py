"""The environment side: procedural houses, navigable space, the pybullet world and NavEnv.

Nothing in this package imports torch or model code.
"""
