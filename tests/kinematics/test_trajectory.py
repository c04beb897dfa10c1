"""Trajectories: minimum-time synchronised joint moves, Cartesian lines, chaining."""

from __future__ import annotations

import re

import numpy as np
import pytest

from labkit.errors import ConfigurationError, JointLimitError, ShapeError, TrajectoryError
from labkit.kinematics import SEED_ARM as ARM
from labkit.kinematics import rot_x, rot_z, slerp
from labkit.kinematics.closed_form import LIMIT_TOL
from labkit.kinematics.trajectory import (
    CONTROL_RATE_HZ,
    MAX_SAMPLES,
    JointTrajectory,
    cartesian_line,
    concatenate,
    minimum_duration,
    quintic,
    trapezoidal,
)

PROFILES = {"trapezoidal": trapezoidal, "quintic": quintic}


def random_moves(n: int, seed: int):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(ARM.q_min, ARM.q_max, size=(n, 6))
    q1 = rng.uniform(ARM.q_min, ARM.q_max, size=(n, 6))
    # a few moves dominated by one joint, a few short ones (triangles), a few long ones (cruise)
    q1[: n // 4] = q0[: n // 4] + rng.uniform(-0.05, 0.05, size=(n // 4, 6))
    return q0, np.clip(q1, ARM.q_min, ARM.q_max)


# -- hand-computed cases ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "profile, D, v, a, T",
    [
        ("trapezoidal", 1.0, 1.0, 1.0, 2.0),  # triangle: 1 s up to 1 rad/s, 1 s down
        ("trapezoidal", 4.0, 1.0, 1.0, 5.0),  # 1 s up, 3 s at 1 rad/s, 1 s down
        ("trapezoidal", 0.25, 1.0, 1.0, 1.0),  # triangle, peak 0.5 rad/s
        ("trapezoidal", 1.0, 1.0, 1 / 1.1, 2 * np.sqrt(1.1)),  # triangle just short of 1 rad/s
        ("trapezoidal", 1.0, 1.0, 1.1, 1 + 1 / 1.1),  # just reaches 1 rad/s for a moment
        ("quintic", 1.0, 1.0, 100.0, 1.875),  # speed-bound: 1.875 D / T = v
        ("quintic", 1.0, 100.0, 1.0, np.sqrt(10 / np.sqrt(3))),  # acceleration-bound
    ],
)
def test_hand_computed_duration(profile, D, v, a, T):
    tr = PROFILES[profile]([0.3], [0.3 + D], v_max=v, a_max=a)
    assert tr.duration == pytest.approx(T, rel=1e-12)
    assert minimum_duration([0.3], [0.3 + D], v_max=v, a_max=a, profile=profile) == pytest.approx(
        T, rel=1e-12
    )


def test_seed_arm_duration_by_hand():
    # joint 1 moves 1 rad (pi rad/s, 6 rad/s^2), joint 2 0.5 rad: k_v = 1/pi, k_a = 1/6,
    # sqrt(1/6) = 0.408 >= 0.318 so a triangle of 2 sqrt(1/6) s; joint 1's acceleration binds
    q1 = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    tr = trapezoidal(np.zeros(6), q1)
    assert tr.duration == pytest.approx(2 * np.sqrt(1 / 6), rel=1e-12)
    assert np.abs(tr.qdd[:, 0]).max() == pytest.approx(6.0, rel=1e-12)
    assert np.abs(tr.qdd[:, 1]).max() == pytest.approx(3.0, rel=1e-12)


# -- minimum duration: some limit is reached, none is exceeded -----------------------------------
@pytest.mark.parametrize("profile", PROFILES)
def test_duration_is_the_minimum(profile):
    q0s, q1s = random_moves(24, seed=1)
    cruised = 0
    for q0, q1 in zip(q0s, q1s):
        tr = PROFILES[profile](q0, q1)
        D = np.abs(q1 - q0)
        k_v, k_a = np.max(D / ARM.v_max), np.max(D / ARM.a_max)
        speed = np.abs(tr.qd).max(axis=0) / ARM.v_max
        acc = np.abs(tr.qdd).max(axis=0) / ARM.a_max
        assert speed.max() <= 1 + 1e-12 and acc.max() <= 1 + 1e-12
        if profile == "trapezoidal":
            # the acceleration limit always binds (the samples of the ramps are exactly +-A)
            assert acc.max() == pytest.approx(1.0, rel=1e-12)
            if np.sqrt(k_a) < k_v:  # a cruise: the speed limit binds too
                cruised += 1
                assert speed.max() == pytest.approx(1.0, rel=1e-12)
        else:
            # the quintic's peaks fall between samples: reached to within sampling error
            # (near the peaks |s'| and |s''| drop by at most 8 and 18 times (dtau)^2,
            # dtau <= dt / 2T)
            dtau = 0.5 / (CONTROL_RATE_HZ * tr.duration)
            if 1.875 * k_v >= np.sqrt(10 / np.sqrt(3) * k_a):
                assert 1 - 8 * dtau**2 <= speed.max() <= 1 + 1e-12
            else:
                assert 1 - 18 * dtau**2 <= acc.max() <= 1 + 1e-12
        # the same shape, 1% faster, breaks a limit
        faster = max(speed.max() / 0.99, acc.max() / 0.99**2)
        assert faster > 1.0
    if profile == "trapezoidal":
        assert cruised >= 5  # the random set exercises both cases


@pytest.mark.parametrize("profile", PROFILES)
def test_endpoints_exact_and_rest_to_rest(profile):
    q0s, q1s = random_moves(6, seed=2)
    for q0, q1 in zip(q0s, q1s):
        tr = PROFILES[profile](q0, q1)
        assert np.array_equal(tr.q[0], q0) and np.array_equal(tr.q[-1], q1)
        assert tr.t[0] == 0.0 and tr.t[-1] == tr.duration
        assert np.all(tr.qd[[0, -1]] == 0.0)
        if profile == "quintic":
            assert np.abs(tr.qdd[[0, -1]]).max() < 1e-9


@pytest.mark.parametrize("profile", PROFILES)
def test_joints_start_and_stop_together(profile):
    q0 = np.radians([10.0, -20.0, 30.0, 0.0, 50.0, -60.0])
    q1 = np.radians([-50.0, 40.0, 35.0, 90.0, 50.0, 100.0])  # joint 5 does not move
    tr = PROFILES[profile](q0, q1)
    moving = q1 != q0
    progress = (tr.q[:, moving] - q0[moving]) / (q1 - q0)[moving]
    assert np.abs(progress - progress[:, :1]).max() < 1e-12  # one common s(t)
    assert np.all(tr.q[:, ~moving] == q0[~moving])
    # every moving joint is in motion at every interior sample and at rest at both ends
    assert np.all(np.abs(tr.qd[1:-1, moving]) > 0)


@pytest.mark.parametrize("profile", PROFILES)
def test_sampled_at_the_control_rate(profile):
    tr = PROFILES[profile](np.zeros(6), np.full(6, 0.7), rate=CONTROL_RATE_HZ)
    dt = np.diff(tr.t)
    assert np.allclose(dt[:-1], 1 / CONTROL_RATE_HZ, rtol=0, atol=1e-12)
    assert 0 < dt[-1] <= 1 / CONTROL_RATE_HZ + 1e-12
    assert len(tr) == int(np.ceil(tr.duration * CONTROL_RATE_HZ - 1e-9)) + 1
    slow = PROFILES[profile](np.zeros(6), np.full(6, 0.7), rate=50)
    assert slow.duration == tr.duration and np.allclose(np.diff(slow.t)[:-1], 0.02)


@pytest.mark.parametrize("profile", PROFILES)
def test_velocity_continuous_and_consistent(profile):
    q0s, q1s = random_moves(6, seed=3)
    for q0, q1 in zip(q0s, q1s):
        tr = PROFILES[profile](q0, q1)
        dt = np.diff(tr.t)[:, None]
        # velocity is continuous: it changes by at most a_max per second between samples
        assert np.all(np.abs(np.diff(tr.qd, axis=0)) <= ARM.a_max * dt * (1 + 1e-9) + 1e-12)
        # qd (and qdd) are the derivatives of q (and qd): central differences agree to O(dt)
        # where the trapezoid's acceleration switches, O(jerk dt^2) elsewhere
        fd_qd = np.gradient(tr.q, tr.t, axis=0)[1:-1]
        if profile == "trapezoidal":
            assert np.all(np.abs(fd_qd - tr.qd[1:-1]) <= ARM.a_max / CONTROL_RATE_HZ)
        else:
            D, T = np.abs(q1 - q0), tr.duration
            jerk = 60.0 * D / T**3  # peak of |d3q/dt3|, at tau = 0 and 1
            assert np.all(np.abs(np.diff(tr.qdd, axis=0)) <= jerk * dt * (1 + 1e-9) + 1e-12)
            assert np.all(np.abs(fd_qd - tr.qd[1:-1]) <= jerk / CONTROL_RATE_HZ**2)
            fd_qdd = np.gradient(tr.qd, tr.t, axis=0)[1:-1]
            assert np.all(np.abs(fd_qdd - tr.qdd[1:-1]) <= 500 * D / T**4 / CONTROL_RATE_HZ**2)


def test_trapezoid_acceleration_jumps_quintic_does_not():
    q1 = np.full(6, 1.0)
    trap, quin = trapezoidal(np.zeros(6), q1), quintic(np.zeros(6), q1)
    # joint 1 binds (6 rad/s^2 for 1 rad) and the move is a triangle: +6 straight to -6
    assert np.abs(np.diff(trap.qdd[:, 0])).max() == pytest.approx(12.0)
    assert np.abs(np.diff(quin.qdd[:, 0])).max() < 0.05 * np.abs(quin.qdd[:, 0]).max()


@pytest.mark.parametrize("profile", PROFILES)
def test_zero_length_move(profile):
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    tr = PROFILES[profile](q, q.copy())
    assert tr.duration == 0.0 and len(tr) == 1
    assert np.array_equal(tr.q, q[None]) and np.all(tr.qd == 0) and np.all(tr.qdd == 0)


def test_scalar_and_custom_limits():
    tr = trapezoidal([0.0, 0.0], [1.0, -2.0], v_max=1.0, a_max=[1.0, 4.0])
    # joint 1: D/a = 1, joint 2: 2/4 = 0.5 -> k_a = 1; k_v = 2 -> cruise: T = 2 + 1/2
    assert tr.duration == pytest.approx(2.5)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(q0=np.zeros(6), q1=np.zeros(5)), ShapeError, "q1 of shape"),
        (dict(q0=np.zeros((2, 6)), q1=np.zeros(6)), TrajectoryError, "one joint vector"),
        (dict(q0=np.zeros(6), q1=np.full(6, np.nan)), ValueError, "NaN"),
        (
            dict(q0=np.zeros(6), q1=np.ones(6), v_max=-1.0),
            TrajectoryError,
            "v_max must be finite and > 0",
        ),
        (dict(q0=np.zeros(6), q1=np.ones(6), a_max=[1.0, 2.0]), TrajectoryError, "a_max must be"),
        (dict(q0=np.zeros(6), q1=np.ones(6), rate=0.0), ConfigurationError, "rate"),
        (dict(q0=np.zeros(6), q1=np.full(6, 3.5)), JointLimitError, "q1: joint 1 is at 200.5 deg"),
        (dict(q0=[0.0, 0.0], q1=[1.0, 1.0]), TrajectoryError, "needs v_max and a_max"),
    ],
)
@pytest.mark.parametrize("profile", PROFILES)
def test_bad_input(profile, kwargs, error, match):
    with pytest.raises(error, match=match):
        PROFILES[profile](**kwargs)


def test_a_rate_too_high_is_refused_before_anything_is_allocated():
    """Issue 18: rate=1e9 used to allocate past 6 GB; now the message gives the count and limit."""
    import tracemalloc

    q1 = np.array([1.0, 0.5, 1.0, 0.0, 0.8, 0.0])
    T0 = ARM.fk_tool(Q_FRONT)
    T1 = T0.copy()
    T1[2, 3] -= 0.10
    calls = [
        lambda: trapezoidal(np.zeros(6), q1, rate=1e9),
        lambda: quintic(np.zeros(6), q1, rate=1e9),
    ]
    calls.append(lambda: cartesian_line(ARM, T0, T1, Q_FRONT, rate=1e9))
    for call in calls:
        tracemalloc.start()
        try:
            with pytest.raises(
                ConfigurationError,
                match=r"needs \d\.\d+e\+0\d samples, more than "
                rf"MAX_SAMPLES = {MAX_SAMPLES}; sample it at a lower rate",
            ):
                call()
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peak < 2**20  # under 1 MB: nothing sized by the sample count was allocated


def test_the_sample_limit_is_the_count_of_samples(monkeypatch):
    from labkit.kinematics.trajectory import profiles

    tr = trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0, rate=10)  # 2 s: 21 samples
    assert len(tr) == 21
    monkeypatch.setattr(profiles, "MAX_SAMPLES", 22)  # room for 20 ticks, t = 0 and an odd end
    assert len(trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0, rate=10)) == 21
    monkeypatch.setattr(profiles, "MAX_SAMPLES", 21)
    with pytest.raises(ConfigurationError, match="MAX_SAMPLES = 21"):
        trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0, rate=10)


def test_minimum_duration_unknown_profile():
    with pytest.raises(ConfigurationError, match="'trapezoidal' or 'quintic'"):
        minimum_duration(np.zeros(6), np.ones(6), profile="cubic")


# -- chaining -----------------------------------------------------------------------------------
def test_concatenate():
    qa, qb, qc = np.zeros(6), np.full(6, 0.5), np.array([0.5, -0.2, 0.5, 0.5, 0.1, 0.5])
    a, b, c = trapezoidal(qa, qb), quintic(qb, qc), trapezoidal(qc, qc)
    abc = concatenate([a, b, c])
    assert abc.duration == pytest.approx(a.duration + b.duration)
    assert len(abc) == len(a) + len(b) - 1
    assert np.all(np.diff(abc.t) > 0) and abc.t[-1] == pytest.approx(abc.duration)
    assert np.array_equal(abc.q[0], qa) and np.array_equal(abc.q[-1], qc)
    assert np.array_equal(abc.q[len(a) - 1], qb)
    assert np.abs(np.diff(abc.qd, axis=0)).max() <= ARM.a_max.max() / CONTROL_RATE_HZ + 1e-12


def test_concatenate_errors():
    a = trapezoidal(np.zeros(6), np.full(6, 0.5))
    with pytest.raises(TrajectoryError, match="starts 0.5 rad away"):
        concatenate([a, a])
    with pytest.raises(TrajectoryError, match="at least one"):
        concatenate([])
    with pytest.raises(TrajectoryError, match="sampled at 100.0 Hz"):
        concatenate([a, trapezoidal(a.q_end, np.zeros(6), rate=100)])
    moving = JointTrajectory(
        a.t[:2], a.q_end[None].repeat(2, 0), np.ones((2, 6)), np.zeros((2, 6)), a.t[1]
    )
    with pytest.raises(TrajectoryError, match="velocity would jump"):
        concatenate([a, moving])


# -- Cartesian lines ------------------------------------------------------------------------------
Q_FRONT = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])


def _distance_to_segment(p, a, b):
    u = (b - a) / np.linalg.norm(b - a)
    along = np.clip((p - a) @ u, 0, np.linalg.norm(b - a))
    return np.linalg.norm(p - (a + along[:, None] * u), axis=-1)


@pytest.mark.parametrize("tool", [True, False])
def test_cartesian_line_stays_on_the_line(tool):
    fk = ARM.fk_tool if tool else ARM.fk
    T0 = fk(Q_FRONT)
    T1 = T0 @ rot_z(0.5) @ rot_x(-0.3)
    T1[:3, 3] = T0[:3, 3] + [-0.06, 0.08, -0.05]
    tr = cartesian_line(ARM, T0, T1, Q_FRONT, tool=tool)
    T = fk(tr.q)
    assert _distance_to_segment(T[:, :3, 3], T0[:3, 3], T1[:3, 3]).max() < 1e-9
    # the orientation follows the slerp, in step with the position
    s = np.linalg.norm(T[:, :3, 3] - T0[:3, 3], axis=-1) / np.linalg.norm(T1[:3, 3] - T0[:3, 3])
    assert np.abs(T[:, :3, :3] - slerp(T0[:3, :3], T1[:3, :3], s)).max() < 1e-8
    assert np.abs(T[-1] - T1).max() < 1e-9 and np.array_equal(tr.q[0], Q_FRONT)
    # the joints are continuous and within their limits
    dt = np.diff(tr.t)[:, None]
    assert np.all(np.abs(np.diff(tr.q, axis=0)) <= ARM.v_max * dt * (1 + 1e-6))
    assert np.all(ARM.within_limits(tr.q))
    assert np.all(np.abs(tr.qd) <= ARM.v_max * (1 + 1e-6)) and np.all(
        np.abs(tr.qdd) <= ARM.a_max * (1 + 1e-6)
    )


@pytest.mark.slow
def test_cartesian_line_timing_and_velocities():
    T0 = ARM.fk_tool(Q_FRONT)
    T1 = T0.copy()
    T1[:3, 3] += [0.0, 0.0, -0.25]
    tr = cartesian_line(ARM, T0, T1, Q_FRONT, v_lin=0.2, a_lin=0.5)
    # 0.25 m at 0.2 m/s and 0.5 m/s^2: 0.4 s up (4 cm), 0.85 s at 0.2 m/s (17 cm), 0.4 s down
    assert tr.duration == pytest.approx(1.65, rel=1e-12)
    p = ARM.fk_tool(tr.q)[:, :3, 3]
    speed = np.linalg.norm(np.gradient(p, tr.t, axis=0), axis=-1)
    assert speed.max() == pytest.approx(0.2, rel=1e-6)
    # the finite-difference joint speeds agree with J^-1 times the tool twist
    k = slice(10, -10)
    twist = np.zeros((len(tr), 6))
    twist[:, :3] = np.gradient(p, tr.t, axis=0)
    qd_exact = np.linalg.solve(ARM.jacobian(tr.q[k], tool=True), twist[k][..., None])[..., 0]
    assert np.abs(qd_exact - tr.qd[k]).max() < 1e-4


def test_cartesian_line_through_the_wrist_singularity_by_joint_5():
    # joint 5 alone swings the straight wrist through q5 = 0: the line is exactly that motion
    qa = np.array([0.2, 0.6, 1.4, 0.7, 0.3, 0.3])
    qb = qa.copy()
    qb[4] = -0.3
    tr = cartesian_line(ARM, ARM.fk(qa), ARM.fk(qb), qa, tool=False, rate=200)  # a sample at q5 = 0
    assert np.abs(tr.q[:, 4]).min() < 1e-12
    assert np.allclose(tr.q[:, [0, 1, 2, 3, 5]], qa[[0, 1, 2, 3, 5]], atol=1e-9)
    assert np.allclose(tr.q[-1], qb, atol=1e-9)


def test_cartesian_line_pure_rotation_and_zero_move():
    T0 = ARM.fk_tool(Q_FRONT)
    tr = cartesian_line(ARM, T0, T0 @ rot_z(0.8), Q_FRONT)
    assert np.ptp(ARM.fk_tool(tr.q)[:, :3, 3], axis=0).max() < 1e-9
    # 0.8 rad at 1 rad/s and 2 rad/s^2: 0.5 s up, 0.3 s cruise, 0.5 s down
    assert tr.duration == pytest.approx(1.3, rel=1e-12)
    still = cartesian_line(ARM, T0, T0, Q_FRONT)
    assert still.duration == 0.0 and len(still) == 1


def _with_position(T, p):
    T = T.copy()
    T[:3, 3] = p
    return T


def test_cartesian_line_leaves_the_workspace():
    # the top of the workspace dips above the base axis (the 5 cm shoulder offset): a chord
    # between two reachable points 57.7 cm above the shoulder passes 1 mm beyond reach
    T = ARM.fk(np.array([np.pi / 2, 1.45, 1.5, 0.0, 0.6, 0.0]))
    Ta, Tb = _with_position(T, [0.0, 0.05, 0.577]), _with_position(T, [0.0, -0.05, 0.577])
    qa, found = ARM.ik(Ta).nearest(np.zeros(6))
    assert found and ARM.ik(Tb).within_limits.any()
    with pytest.raises(
        TrajectoryError, match=r"leaves the workspace at t = .* beyond the arm's reach"
    ):
        cartesian_line(ARM, Ta, Tb, qa, tool=False)


def test_cartesian_line_unreachable_goal():
    T0 = ARM.fk_tool(Q_FRONT)
    with pytest.raises(
        TrajectoryError, match="^T_goal is out of reach: the wrist centre is 0.871 m"
    ):
        cartesian_line(ARM, T0, _with_position(T0, [1.0, 0.0, 0.2]), Q_FRONT)


def test_cartesian_line_breaks_a_joint_limit():
    qa = np.array([np.radians(160), 0.6, 1.9, 0.4, -0.7, 1.1])
    qb = qa.copy()
    qb[0] = np.radians(-160)
    with pytest.raises(
        TrajectoryError, match=r"breaks joint 1's limits .* outside \[-170, 170\] deg"
    ):
        cartesian_line(ARM, ARM.fk_tool(qa), ARM.fk_tool(qb), qa)


def _across_the_base_axis(y):
    qref = np.array([0.0, 1.2, 1.0, 0.0, 0.8, 0.0])
    T = ARM.fk(qref)
    Ta, Tb = _with_position(T, [0.1, y, 0.3]), _with_position(T, [-0.1, y, 0.3])
    qa, found = ARM.ik(Ta).nearest(qref)
    assert found
    return Ta, Tb, qa


def test_cartesian_line_through_a_singularity():
    # the wrist centre passes 0.1 mm from the base axis: joint 1 must turn half a turn at once
    Ta, Tb, qa = _across_the_base_axis(1e-4)
    with pytest.raises(TrajectoryError, match="passes a singularity .* jumps by"):
        cartesian_line(ARM, Ta, Tb, qa, tool=False)


def _suggested(message):
    return {k: float(v) for k, v in re.findall(r"(v_lin|a_lin|w_max|dw_max) = ([0-9.]+)", message)}


def test_cartesian_line_too_fast_suggests_limits_that_work():
    # the wrist centre passes 2 cm from the base axis: joint 1 must turn fast there
    Ta, Tb, qa = _across_the_base_axis(0.02)
    with pytest.raises(
        TrajectoryError, match=r"joint 1 speed .* times its limit of 180 deg/s"
    ) as info:
        cartesian_line(ARM, Ta, Tb, qa, tool=False)
    fix = _suggested(str(info.value))
    assert set(fix) == {"v_lin", "a_lin"} and 0.01 < fix["v_lin"] < 0.25
    tr = cartesian_line(ARM, Ta, Tb, qa, tool=False, **fix)
    ratio = max((np.abs(tr.qd) / ARM.v_max).max(), (np.abs(tr.qdd) / ARM.a_max).max())
    assert 0.95 < ratio <= 1.0  # within the limits, and not far too cautious


def test_cartesian_line_too_fast_acceleration():
    T0 = ARM.fk_tool(Q_FRONT)
    T1 = _with_position(T0, T0[:3, 3] + [0.0, 0.0, -0.1])
    with pytest.raises(
        TrajectoryError, match=r"joint 3 acceleration 565 deg/s\^2 at t = 0.000 s"
    ) as info:
        cartesian_line(ARM, T0, T1, Q_FRONT, a_lin=1.0)
    fix = _suggested(str(info.value))
    assert fix["a_lin"] < 1.0 / 1.23  # 1.23 times the limit: a_lin / 1.23 or less
    cartesian_line(ARM, T0, T1, Q_FRONT, **fix)


def test_cartesian_line_bad_input():
    T0 = ARM.fk_tool(Q_FRONT)
    with pytest.raises(TrajectoryError, match="not the T_07 .* or tool=False"):
        cartesian_line(ARM, ARM.fk(Q_FRONT), T0, Q_FRONT)
    with pytest.raises(TrajectoryError, match="must be finite and > 0"):
        cartesian_line(ARM, T0, T0, Q_FRONT, v_lin=0.0)
    with pytest.raises(TrajectoryError, match="single poses"):
        cartesian_line(ARM, T0[None], T0, Q_FRONT)
    with pytest.raises(JointLimitError, match="q_start: joint 5"):
        cartesian_line(ARM, T0, T0, Q_FRONT + [0, 0, 0, 0, 3.0, 0])
    with pytest.raises(ValueError, match="not a rigid transform"):
        cartesian_line(ARM, T0, np.diag([1.0, 1.0, -1.0, 1.0]), Q_FRONT)


@pytest.mark.parametrize("beyond, ok", [(0.5 * LIMIT_TOL, True), (2.0 * LIMIT_TOL, False)])
def test_joint_moves_and_lines_share_the_limit_tolerance(beyond, ok):
    # joint 5 just above its upper limit: within LIMIT_TOL it counts as inside, for every planner
    q = Q_FRONT.copy()
    q[4] = ARM.q_max[4] + beyond
    T0 = ARM.fk_tool(q)
    calls = {
        "q0": lambda: trapezoidal(q, Q_FRONT),
        "q1": lambda: quintic(Q_FRONT, q),
        "q_start": lambda: cartesian_line(ARM, T0, T0, q),
    }
    for name, call in calls.items():
        if ok:
            call()
        else:
            with pytest.raises(
                JointLimitError,
                match=rf"^{name}: joint 5 is at 120\.0 deg, outside its limits \[-120, 120\] deg$",
            ):
                call()


def test_cartesian_line_rejects_a_start_pose_that_is_only_turned():
    T0 = ARM.fk_tool(Q_FRONT)
    with pytest.raises(
        TrajectoryError,
        match=r"not the T_07 \(tool\) pose of q_start: it is 0 m and 0\.00573 deg away",
    ):
        cartesian_line(ARM, T0 @ rot_z(1e-4), T0, Q_FRONT)
    cartesian_line(ARM, T0 @ rot_z(1e-7), T0, Q_FRONT)  # within START_POSE_TOL = 1e-6 rad


def test_duration_is_the_last_sample_time():
    a = trapezoidal(np.zeros(6), np.full(6, 0.5))
    b = cartesian_line(ARM, ARM.fk_tool(Q_FRONT), ARM.fk_tool(Q_FRONT) @ rot_z(0.2), Q_FRONT)
    for tr in (
        a,
        b,
        concatenate([a, trapezoidal(a.q_end, np.zeros(6))]),
        quintic(np.zeros(6), np.zeros(6)),
    ):
        assert tr.duration == tr.t[-1]
    with pytest.raises(
        ConfigurationError,
        match=r"duration 1\.0 s is not its last sample time t\[-1\] = .*pass duration=t\[-1\]",
    ):
        JointTrajectory(a.t, a.q, a.qd, a.qdd, 1.0)
