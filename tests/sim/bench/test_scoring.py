"""The bench rig scores from the world, not from the controller's word.

Fake coordinators (run through ``BenchRig.run_trial(..., coordinator=...)``) drive the real rig's
I/O -- ``io.grip``, the arm controller, the vision system -- and every one of them *reports*
success; none reads the world's truth. The rig's scorer must see through each of them. And a bug
inside a trial (a NaN from the vision) is recorded as ``error`` with its traceback, never as a
physical failure.
"""

import numpy as np
import pytest

from labkit.sim.bench.coordinator import RELEASE_TIME, Coordinator, State
from labkit.sim.bench.gripper import FINGER_MAX_OPENING
from labkit.sim.bench.perception import Detection
from labkit.sim.bench.rig import BenchRig
from labkit.sim.task import StateMachine

#: Scenes whose honest pick succeeds (checked below), and one of them with a tomato in reach.
SEED = 3
TOMATO_SEED = 7


@pytest.fixture(scope="module")
def rig():
    r = BenchRig(calibration_poses=12, template_views=3)
    yield r
    r.close()


class _ClaimsSuccess(Coordinator):
    """Says it picked, and never moves the arm."""

    def _run(self, rep):
        self._enter(State.POWER_ON)
        self._enter(State.LOOK)
        rep.target = self.vision.targets(self._look("the table"))[0]


class _OpensOnTheWay(Coordinator):
    """The real pick, but the hand opens as the transport begins (the pepper falls on the table);
    it then carries on and reports success."""

    def _enter(self, state):
        super()._enter(state)
        if state is State.TRANSPORT:
            self.io.grip(FINGER_MAX_OPENING)
            self.io.wait(RELEASE_TIME)


class _DistractorsOnly:
    """A vision system that offers what the real one recognised as *not* a pepper."""

    def __init__(self, vision):
        self.vision = vision

    def targets(self, image):
        return [d for d in self.vision.detect(image) if d.kind is not None and not d.is_target]

    def finger_clearance(self, *args):
        return self.vision.finger_clearance(*args)


def _picks_the_distractor(io, vision, layout):
    return Coordinator(io, _DistractorsOnly(vision), layout)


class _NaNVision:
    """A vision system with a bug: its one target's position is NaN."""

    def targets(self, image):
        nan = np.full(3, np.nan)
        return [Detection("pepper", 1.0, "red", (320.0, 240.0), nan, 0.0, 0.12, 0.056, 1e3)]

    def finger_clearance(self, *args):
        return 0.0


def test_the_honest_pick_of_these_scenes_succeeds(rig):
    for seed in (SEED, TOMATO_SEED):
        r = rig.run_trial(seed)
        assert r.success and r.failure is None, (seed, r.failure, r.detail)


def test_a_claimed_success_without_moving_is_not_delivered(rig):
    r = rig.run_trial(SEED, coordinator=_ClaimsSuccess)
    assert r.states[-1][0] == "done"  # the coordinator did say so
    assert not r.success and r.failure == "not_delivered"


def test_a_pepper_let_go_on_the_way_is_dropped(rig):
    r = rig.run_trial(SEED, coordinator=_OpensOnTheWay)
    assert r.states[-1][0] == "done" and r.move_to_target_s is not None
    assert not r.success and r.failure == "dropped"
    assert not any(rig.world.in_bin(i) for i in range(len(rig.world.items)))


def test_a_distractor_in_the_bin_is_the_wrong_object(rig):
    assert "tomato" in [it.spec.name for it in rig.scene(TOMATO_SEED)]
    r = rig.run_trial(TOMATO_SEED, coordinator=_picks_the_distractor)
    assert r.states[-1][0] == "done" and r.target_kind == "red_tomato"
    assert not r.success and r.failure == "wrong_object"


def test_a_nan_from_the_vision_is_an_error_with_its_traceback(rig):
    r = rig.run_trial(
        SEED, coordinator=lambda io, vision, layout: Coordinator(io, _NaNVision(), layout)
    )
    assert not r.success and r.failure == "error"
    assert r.detail.startswith("NonFiniteError: the vision reported a target at [nan, nan, nan]")
    assert "Traceback" in r.traceback and "_check_detections" in r.traceback
    assert r.states[-1][0] == "failed"


def test_a_coordinator_is_any_state_machine_on_the_rigs_io(rig):
    assert issubclass(Coordinator, StateMachine)
    # the rig is left usable after the fakes: the same seed scores as before, bit for bit
    assert rig.run_trial(SEED) == rig.run_trial(SEED)
