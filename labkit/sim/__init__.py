"""The PyBullet picking rig of section 4.1 (bench): world, I/O, controller, vision, coordinator.

The controller knows the world only through :class:`~labkit.sim.bench.RigIO` (camera images and
joint readings); :class:`~labkit.sim.bench.BenchWorld` holds the ground truth used to build
scenes and to score trials.

Names load on first use, so ``labkit --help`` does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "BenchLayout": "bench",
    "BenchWorld": "bench",
    "RigIO": "bench",
    "DEFAULT_LAYOUT": "bench",
    "Coordinator": "coordinator",
    "Failure": "coordinator",
    "PickReport": "coordinator",
    "State": "coordinator",
    "BenchRig": "trial",
    "Faults": "trial",
    "RigSetup": "trial",
    "TrialResult": "trial",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"labkit.sim.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'labkit.sim' has no attribute {name!r}")
