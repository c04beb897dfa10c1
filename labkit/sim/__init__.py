"""The PyBullet scenarios of sections 3 and 4.1 over one task skeleton.

A short tour:

:mod:`labkit.sim.task`
    What every scenario shares: the scored trial (:class:`TrialResult`, a row of
    ``trials.jsonl``) and the abort that ends a pick with the scenario's failure (:class:`Abort`).
:mod:`labkit.sim.client`
    The shared PyBullet client (:class:`~labkit.sim.client.Simulation`), the I/O base every rig's
    controller talks through (:class:`~labkit.sim.client.SimIO`), pose and quaternion helpers.
:mod:`labkit.sim.bench`
    Section 4.1's bench: the arm on a table, a fixed camera, produce and a bin
    (:class:`~labkit.sim.bench.BenchRig`); its pybullet-free :mod:`labkit.sim.bench.layout` and
    :mod:`labkit.sim.bench.faults`.
:mod:`labkit.sim.greenhouse`
    Section 3's greenhouse: a stereo pair and a pruner on a gantry in front of a pepper plant
    (:class:`~labkit.sim.greenhouse.GreenhouseRig`); its pybullet-free
    :mod:`labkit.sim.greenhouse.layout`.
:mod:`labkit.sim.produce`, :mod:`labkit.sim.record`
    Shared by both: the produce catalogue and scene sampling, and the recording of a trial.

In every scenario the controller knows the world only through its rig's I/O (camera images and
joint or axis readings, e.g. :class:`~labkit.sim.bench.RigIO`); the world
(:class:`~labkit.sim.bench.BenchWorld`) holds the ground truth used to build scenes and to score
trials. Checks and 3D views import the layouts, never the worlds.

Names load on first use, so ``labkit --help`` does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "Abort": "task",
    "TrialResult": "task",
    "BenchLayout": "bench.layout",
    "DEFAULT_LAYOUT": "bench.layout",
    "BenchWorld": "bench.world",
    "RigIO": "bench.world",
    "Coordinator": "bench.coordinator",
    "Failure": "bench.coordinator",
    "PickReport": "bench.coordinator",
    "State": "bench.coordinator",
    "BenchRig": "bench.rig",
    "RigSetup": "bench.rig",
    "Faults": "bench.faults",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"labkit.sim.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'labkit.sim' has no attribute {name!r}")
