"""The PyBullet picking rig of section 4.1 (bench): world, I/O, controller, vision, coordinator.

The controller knows the world only through :class:`~labkit.sim.bench.RigIO` (camera images and
joint readings); :class:`~labkit.sim.bench.BenchWorld` holds the ground truth used to build
scenes and to score trials.
"""

from labkit.sim.bench import DEFAULT_LAYOUT, BenchLayout, BenchWorld, RigIO
from labkit.sim.coordinator import Coordinator, Failure, PickReport, State
from labkit.sim.trial import BenchRig, Faults, RigSetup, TrialResult

__all__ = [
    "BenchLayout", "BenchWorld", "RigIO", "DEFAULT_LAYOUT",
    "Coordinator", "Failure", "PickReport", "State",
    "BenchRig", "Faults", "RigSetup", "TrialResult",
]
