"""Torque laws (:class:`~drake_singular.laws.base.TorqueLaw`): the Chang–Khatib
singularity strategy (:mod:`.chang_khatib`, its targets in :mod:`.targets`; compiled
for the PUMA in :mod:`.compiled`), the
operational-space baselines (:mod:`.osc`) and the task-space tracking they share
(:mod:`.tracking`)."""
