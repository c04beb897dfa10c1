"""The PyBullet scenarios of sections 3 and 4.1 over one task skeleton.

A short tour
------------

:mod:`labkit.sim.task` (no PyBullet)
    What every scenario shares: the coordinator's report (:class:`~labkit.sim.task.TaskReport`),
    the abort that ends a pick with the scenario's failure (:class:`~labkit.sim.task.Abort`), the
    state-machine skeleton (:class:`~labkit.sim.task.StateMachine`: states with their times, the
    task's time budget, recovery, and the line between "cannot be done physically" --
    ``unreachable`` -- and a bug -- ``error``, with its traceback), the ground truth at the end of a
    trial (:class:`~labkit.sim.task.Truth`), the pure scorer
    (:func:`~labkit.sim.task.score`) and the scored trial (:class:`~labkit.sim.task.TrialResult`,
    a row of ``trials.jsonl``).
:mod:`labkit.sim.client`
    The one PyBullet client per rig (:class:`~labkit.sim.client.Simulation`), PyBullet's quirks
    wrapped once (its C banners kept off stdout: :func:`~labkit.sim.client.quiet_c_output`),
    the I/O base every rig's controller talks through (:class:`~labkit.sim.client.SimIO`), and
    PyBullet's flat (position, quaternion) tuples turned into poses and back (the rotation maths
    itself lives in :mod:`labkit.kinematics.rotations`).
:mod:`labkit.sim.bench`
    Section 4.1's bench: the arm on a table, a fixed camera, produce and a bin
    (:class:`~labkit.sim.bench.BenchRig`); its pybullet-free :mod:`~labkit.sim.bench.layout`,
    :mod:`~labkit.sim.bench.faults` and :mod:`~labkit.sim.bench.gripper`; the world and its I/O,
    the arm controller, the vision system, the calibration and the coordinator.
:mod:`labkit.sim.greenhouse`
    Section 3's greenhouse: a stereo pair and a pruner on a gantry in front of a pepper plant
    (:class:`~labkit.sim.greenhouse.GreenhouseRig`); its pybullet-free
    :mod:`~labkit.sim.greenhouse.layout`; the world, the stereo vision and the coordinator.
:mod:`labkit.sim.produce`, :mod:`labkit.sim.record`
    Shared by both: the produce catalogue and scene sampling, and the recording of a trial.
:mod:`labkit.sim.cli`
    ``labkit pick``.

In every scenario the controller knows the world only through its rig's I/O (camera images and
joint or axis readings, e.g. :class:`~labkit.sim.bench.RigIO`); the world
(:class:`~labkit.sim.bench.BenchWorld`) holds the ground truth used to build scenes and to score
trials, and nothing else reads it. Checks and 3D views import the layouts, never the worlds.

Adding a scenario
-----------------

A new scenario is a sub-package ``labkit/sim/<name>/`` with

1. ``layout.py``: what the controller, checks and views are told (drawings, datasheets, the
   scene's description and its seeded sampler), importing no PyBullet (add it to
   ``tests/sim/test_layout_imports.py``);
2. ``world.py``: the world (builds a scene in a :class:`~labkit.sim.client.Simulation`,
   ``reset(scene, ...)`` from nothing each trial, conditions passed in as one frozen object) with a
   ``truth()`` that returns a :class:`~labkit.sim.task.Truth`, and its I/O, a
   :class:`~labkit.sim.client.SimIO` subclass with the rig's sensors and commands only;
3. a coordinator on :class:`~labkit.sim.task.StateMachine`: ``State`` and ``Failure`` enums (with
   ``DONE``/``FAILED`` and ``UNREACHABLE``/``TIMEOUT``/``ERROR``), a report subclassing
   :class:`~labkit.sim.task.TaskReport` with its timings, ``timeout_s``, ``_run`` (each step begun
   with ``_enter(state)``, giving up with :class:`~labkit.sim.task.Abort`) and ``_recover``;
4. ``rig.py``: builds the world, its I/O and the controller's parts once, and a
   ``run_trial(seed, ..., coordinator=None)`` that resets the world, runs the coordinator and
   scores ``score(world.truth(), report)`` into a :class:`~labkit.sim.task.TrialResult`.

Tests go to ``tests/sim/<name>/`` (marked ``sim`` by ``tests/sim/conftest.py``), with fake
coordinators run through ``run_trial(coordinator=...)`` to show the scorer is not fooled.

Names load on first use, so ``labkit --help`` does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "Abort": "task",
    "TaskReport": "task",
    "StateMachine": "task",
    "Truth": "task",
    "Outcome": "task",
    "score": "task",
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
    "WorldFaults": "bench.faults",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"labkit.sim.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'labkit.sim' has no attribute {name!r}")
