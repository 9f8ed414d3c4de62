"""Torque laws (:class:`~drake_singular.laws.base.TorqueLaw`): the Chang–Khatib
singularity strategy (:mod:`.chang_khatib`, its targets in :mod:`.targets`), the
operational-space baselines (:mod:`.osc`) and the task-space tracking they share
(:mod:`.tracking`)."""
