"""The pick coordinator taking over mid-way (``resumed``): the phase it goes on from, told by
what the gripper was told (its driver's history) and where the tool is; nothing it commands
twice. Fakes only: no PyBullet."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.sim.bench.controller import MoveResult, down_pose
from labkit.sim.bench.coordinator import (
    APPROACH_HEIGHT,
    GRIP_TIME,
    LIFT_HEIGHT,
    RELEASE_HEIGHT,
    Coordinator,
    State,
)
from labkit.sim.bench.gripper import FINGER_MAX_OPENING
from labkit.sim.bench.layout import DEFAULT_LAYOUT as L
from labkit.sim.bench.layout import GRASP_Z

DT = 1 / 240
OPEN = FINGER_MAX_OPENING


class _IO:
    def __init__(self, t, q, fingers):
        self.dt, self.time = DT, t
        self.q, self.f = np.asarray(q, dtype=float), np.asarray(fingers, dtype=float)
        self.log = []

    def joints(self):
        return self.q.copy()

    def fingers(self):
        return self.f.copy()

    def grip(self, opening):
        self.log.append(("grip", round(float(opening), 3)))
        self.f = np.full(2, 0.01 if opening < OPEN else OPEN)  # a pepper 20 mm across between

    def wait(self, s):
        self.time += int(round(s / DT)) * DT


class _Arm:
    """The arm: the tool where it is told, and each move logged."""

    def __init__(self, io, T_07):
        self.io, self.T = io, np.asarray(T_07, dtype=float)

    def tool_pose(self):
        return self.T.copy()

    def joints_for(self, T_07, q_ref=None):
        return np.asarray(q_ref, dtype=float) + 0.01

    def move_time(self, q, q_ref):
        return float(np.abs(np.asarray(q) - np.asarray(q_ref)).sum())

    def _moved(self, op, q=None, T=None):
        self.io.log.append((op,))
        if q is not None:
            self.io.q = np.asarray(q, dtype=float)
        if T is not None:
            self.T = np.asarray(T, dtype=float)
        return MoveResult(True, False, 0.1, 0.0)

    def move_joints(self, q_goal):
        q = np.asarray(q_goal, dtype=float)
        T = down_pose(*L.bin_centre, L.table_z + RELEASE_HEIGHT, 0.0)
        if np.allclose(q, L.home):
            T = down_pose(0.3, -0.3, 0.5, 0.0)  # home: away from the bin
        return self._moved("move_joints", q, T)

    def move_line(self, T_07):
        return self._moved("move_line", T=T_07)


def _coordinator(t, q, fingers, T_07, grips):
    io = _IO(t, q, fingers)
    co = Coordinator(io, None, L, controller=_Arm(io, T_07), resumed=True, grips=grips)
    return co, io


AWAY = down_pose(0.35, -0.05, GRASP_Z + LIFT_HEIGHT, 0.3)  # lifted, on the way to the bin
HOMEWARD = down_pose(0.2, 0.1, 0.45, 0.0)  # between the bin and home
GRIPS = [(10, 0.04, OPEN), (500, 2.0, 0.0)]  # opened at power-on, closed at the grasp


def test_released_and_on_the_way_home_it_only_goes_home():
    grips = [*GRIPS, (900, 4.0, OPEN)]
    co, io = _coordinator(4.7, np.zeros(len(L.home)), [OPEN, OPEN], HOMEWARD, grips)
    rep = co.run()
    assert rep.success and io.log == [("move_joints",)]  # no new pick, no grip
    assert rep.t_released == pytest.approx(4.3) and rep.t_grasped == pytest.approx(2.35)
    assert [s for s, _ in rep.states][:2] == [State.HOME.value, State.DONE.value]


def test_released_and_home_already_it_commands_nothing():
    grips = [*GRIPS, (900, 4.0, OPEN)]
    co, io = _coordinator(5.9, L.home, [OPEN, OPEN], HOMEWARD, grips)
    assert co.run().success and io.log == []


def test_closing_it_waits_out_the_close_and_carries_on_without_closing_again():
    co, io = _coordinator(2.1, np.zeros(len(L.home)), [0.01, 0.01], AWAY, GRIPS)
    rep = co.run()
    assert rep.success and io.log == [("move_joints",), ("grip", OPEN), ("move_joints",)]
    assert rep.t_grasped == pytest.approx(2.0 + round(GRIP_TIME / DT) * DT)


def test_holding_over_the_bin_it_releases_there():
    over = down_pose(*L.bin_centre, L.table_z + RELEASE_HEIGHT, 0.0)
    co, io = _coordinator(3.8, np.zeros(len(L.home)), [0.01, 0.01], over, GRIPS)
    assert co.run().success and io.log == [("grip", OPEN), ("move_joints",)]


def test_at_the_pre_grasp_pose_never_closed_it_descends_and_grasps():
    pre = down_pose(0.35, -0.05, GRASP_Z + APPROACH_HEIGHT, 0.3)
    co, io = _coordinator(1.0, np.zeros(len(L.home)), [OPEN, OPEN], pre, GRIPS[:1])
    rep = co.run()
    assert rep.success
    assert io.log == [("move_line",), ("grip", 0.0), ("move_line",), ("move_joints",),
                      ("grip", OPEN), ("move_joints",)]  # fmt: skip
