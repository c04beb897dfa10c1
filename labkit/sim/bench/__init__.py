"""The bench of section 4.1: the arm on a table, a fixed camera, produce and a bin.

=====================  ==========================================================================
:mod:`.layout`         what the controller, checks and views know: :class:`BenchLayout`, the pick
                       area, the grasp height, the table, the bin, the true camera (no PyBullet)
:mod:`.faults`         :class:`Faults`, the world's share :class:`WorldFaults`, and the registry
                       :data:`FAULTS` (no PyBullet)
:mod:`.world`          :class:`BenchWorld` (the ground truth) and :class:`RigIO` (the controller's
                       only window onto it)
:mod:`.gripper`        the two-finger gripper and its calibration marker (no PyBullet)
:mod:`.controller`     arm motions through the I/O
:mod:`.perception`     the vision system: detections of produce on the table
:mod:`.calibrate`      eye-to-hand calibration with the marker, template training
:mod:`.coordinator`    the pick as a state machine with typed failures (on
                       :class:`labkit.sim.task.StateMachine`)
:mod:`.rig`            :class:`BenchRig`: set-up once, then lay a scene, pick and score
                       (:func:`labkit.sim.task.score` of the world's truth)
=====================  ==========================================================================

Names load on first use, so importing this package does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "BenchLayout": "layout",
    "DEFAULT_LAYOUT": "layout",
    "Faults": "faults",
    "FAULTS": "faults",
    "WorldFaults": "faults",
    "BenchWorld": "world",
    "RigIO": "world",
    "Coordinator": "coordinator",
    "Failure": "coordinator",
    "PickReport": "coordinator",
    "State": "coordinator",
    "BenchRig": "rig",
    "RigSetup": "rig",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
