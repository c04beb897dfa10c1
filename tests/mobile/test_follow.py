"""Regulated pure pursuit on analytic paths, integrated with the odometry's exact arcs."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.costmap import build_costmap
from labkit.mobile.follow import PursuitParams, RegulatedPurePursuit, carrot_point
from labkit.mobile.grid import FREE, OCCUPIED, OccupancyMap
from labkit.mobile.odometry import DEFAULT_BASE, integrate, wheel_speeds_from_twist

DT = 0.02
#: The picking's stop tolerance (m, rad).
STOP = (0.02, np.radians(2.0))


def drive(f, pose, seconds=60.0, trace=False):
    """Run the follower on a perfectly known pose; the last pose and the twists ``(T, 2)``
    (and the pose each was commanded from, if ``trace``)."""
    pose = np.asarray(pose, dtype=np.float64)
    twists, poses = [], []
    for _ in range(int(seconds / DT)):
        poses.append(pose)
        v, w = f.command(pose, DT)
        twists.append((v, w))
        vl, vr = wheel_speeds_from_twist(v, w, DEFAULT_BASE.track)
        pose = integrate(pose, vl * DT, vr * DT, DEFAULT_BASE)
        if f.done:
            break
    if trace:
        return pose, np.asarray(twists), np.asarray(poses)
    return pose, np.asarray(twists)


def circle(R, sign=1.0, n=2000, arc=np.pi):
    t = np.linspace(0.0, arc, n)
    return np.column_stack([R * np.sin(t), sign * (R - R * np.cos(t))])


def test_straight_line_stops_within_the_picking_tolerance():
    path = np.array([[0.0, 0.0], [3.0, 0.0]])
    pose, tw, poses = drive(RegulatedPurePursuit(path), [0.0, 0.12, 0.05], trace=True)
    P = PursuitParams()
    s = np.hypot(*(path[-1] - poses[:, :2]).T)
    near = (s < P.approach_dist) & (tw[:, 0] > 0)  # the approach: slowed as s / approach_dist
    assert near.sum() > 10
    assert np.all(tw[near, 0] <= np.maximum(P.desired_linear_vel * s[near] / P.approach_dist,
                                            P.min_approach_speed) + 1e-9)  # fmt: skip
    assert np.hypot(*(pose[:2] - path[-1])) <= STOP[0]
    assert abs(wrap_angle(pose[2])) <= STOP[1]
    assert tw[:, 0].max() == pytest.approx(PursuitParams().desired_linear_vel)


def test_stop_heading_by_rotating_in_place():
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    f = RegulatedPurePursuit(path, goal_heading=np.pi / 2)
    pose, tw = drive(f, [0.0, 0.0, 0.0])
    assert f.done
    assert np.hypot(*(pose[:2] - path[-1])) <= STOP[0]
    assert abs(wrap_angle(pose[2] - np.pi / 2)) <= STOP[1]
    turning = np.abs(tw[:, 1]) > 0.05
    assert np.all(np.abs(tw[turning, 0]) < 1e-9)  # the final turn is on the spot


@pytest.mark.parametrize("R", [1.0, 2.5])
def test_on_a_circle_the_curvature_is_one_over_r(R):
    f = RegulatedPurePursuit(circle(R))
    f.phase = "track"
    for t in (0.3, 0.8, 1.5):
        pose = [R * np.sin(t), R - R * np.cos(t), t]
        f.segment = 0
        carrot, _ = carrot_point(f.path, pose, 0.6)
        assert np.hypot(*(carrot - pose[:2])) == pytest.approx(0.6, abs=1e-9)
        v, w = f.command(pose, DT)
        assert w / v == pytest.approx(1.0 / R, rel=2e-3)


def test_left_turn_positive_right_turn_negative():
    for sign in (1.0, -1.0):
        _, tw = drive(RegulatedPurePursuit(circle(2.0, sign)), [0.0, 0.0, 0.0], seconds=3.0)
        moving = tw[:, 0] > 0.05
        assert np.all(np.sign(tw[moving, 1]) == sign)


def test_follows_a_circle_and_keeps_the_limits():
    R = 2.0
    path = circle(R, n=1000, arc=0.5 * np.pi)
    pose, tw = drive(RegulatedPurePursuit(path), [0.0, 0.0, 0.0])
    assert np.hypot(*(pose[:2] - path[-1])) <= STOP[0]
    S = DEFAULT_BASE
    assert np.abs(tw[:, 0]).max() <= S.v_max + 1e-12
    assert np.abs(tw[:, 1]).max() <= S.w_max + 1e-12
    acc = np.abs(np.diff(np.vstack([[0.0, 0.0], tw]), axis=0)) / DT
    assert acc[:, 0].max() <= S.a_max + 1e-9 and acc[:, 1].max() <= S.alpha_max + 1e-9


def test_tight_curves_and_obstacles_slow_it_down():
    P = PursuitParams()
    tight = RegulatedPurePursuit(circle(0.5))
    wide = RegulatedPurePursuit(circle(5.0))
    for f in (tight, wide):
        f.phase, f.twist = "track", np.array([P.desired_linear_vel, 0.0])
    v_tight, _ = tight.command([0.0, 0.0, 0.0], DT)
    v_wide, _ = wide.command([0.0, 0.0, 0.0], DT)
    assert v_tight < v_wide
    s = np.full((40, 200), FREE, np.int8)
    s[:, 0] = OCCUPIED
    s[0], s[-1] = OCCUPIED, OCCUPIED
    cm = build_costmap(OccupancyMap(s, 0.05, (0.0, -1.0)), inflation_radius=0.6)
    path = np.array([[0.4, 0.0], [9.0, 0.0]])
    near = RegulatedPurePursuit(path, costmap=cm)
    far = RegulatedPurePursuit(path + [3.0, 0.0], costmap=cm)
    for f in (near, far):
        f.phase, f.twist = "track", np.array([P.desired_linear_vel, 0.0])
    assert near.command([0.4, 0.0, 0.0], DT)[0] < far.command([3.4, 0.0, 0.0], DT)[0]


def test_bad_inputs():
    with pytest.raises(ShapeError):
        RegulatedPurePursuit(np.zeros((1, 2)))
    with pytest.raises(ConfigurationError, match="v_max"):
        RegulatedPurePursuit([[0, 0], [1, 0]], params=PursuitParams(desired_linear_vel=5.0))


@pytest.mark.parametrize("length", [0.03, 0.06, 0.2])
def test_a_short_last_drive_does_not_swing_the_base(length):
    """A drive of a few centimetres (a second viewpoint) with the base 1 cm off the path: the
    carrot was the goal itself, and the 1 m base turned 16-28 degrees towards it (its front
    corner 14-24 cm sideways: a pipe beside a row 8 cm away was hit); steering for the last
    segment extended beyond the goal keeps the heading within a few degrees."""
    f = RegulatedPurePursuit(np.array([[0.0, 0.0], [length, 0.0]]), 0.0)
    pose, worst = np.array([0.0, 0.01, 0.0]), 0.0
    for _ in range(3000):
        if f.done:
            break
        v, w = f.command(pose, 0.02)
        half = 0.5 * DEFAULT_BASE.track * w
        pose = integrate(pose, (v - half) * 0.02, (v + half) * 0.02, DEFAULT_BASE)
        worst = max(worst, abs(pose[2]))
    assert f.done and np.hypot(pose[0] - length, pose[1]) < 0.02
    assert np.degrees(worst) < 4.0
