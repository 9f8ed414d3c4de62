"""Drake systems: the controller LeafSystem, trajectory sources, baselines as systems."""
