"""Experiments on the library: benchmarks, stress tests, the 3R null-space experiment, sweeps."""
