"""Torque laws: the Chang–Khatib singularity strategy and the operational-space baselines."""
