"""Figures (matplotlib) and Meshcat HTML replays of scenario logs."""
