"""Closed-form IK (eqs. 8-26): round trips, branch counts, singular wrist, limits, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labkit.errors import NonFiniteError, NotARotationError, ShapeError, UnreachableError
from labkit.kinematics import BRANCH_INDEX, BRANCH_LABELS, rot_x, trans
from labkit.kinematics import SEED_ARM as arm


def angle_diff(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.mark.slow
def test_round_trip_1e5_random_poses():
    q = arm.random_joints(100_000, seed=2024)
    T = arm.fk(q)
    sol = arm.ik(T)
    assert sol.q.shape == (100_000, 8, 6) and sol.valid.shape == (100_000, 8)
    assert np.isfinite(sol.q).all()
    # every existing branch reproduces the pose
    err = np.abs(arm.fk(sol.q) - T[:, None])[sol.valid]
    assert err.max() < 1e-9
    # the original joints are among the branches (modulo 2 pi)
    gap = angle_diff(sol.q, q[:, None, :]).max(axis=-1)
    gap = np.where(sol.valid, gap, np.inf).min(axis=-1)
    s5 = np.abs(np.sin(q[:, 4]))
    assert gap[s5 > 1e-3].max() < 1e-9
    assert gap.max() < 1e-6  # near the singular wrist theta4/theta6 are ill-conditioned
    # and the original branch is reported within limits
    hit = np.where(sol.valid, angle_diff(sol.q, q[:, None, :]).max(axis=-1), np.inf).argmin(axis=-1)
    assert sol.within_limits[np.arange(len(q)), hit].all()


def test_within_limits_means_within_limits():
    sol = arm.ik(arm.fk(arm.random_joints(20_000, seed=5)))
    qs = sol.q[sol.within_limits]
    assert arm.within_limits(qs).all()
    # and valid-but-outside really is outside
    out = sol.q[sol.valid & ~sol.within_limits]
    assert out.size and not arm.within_limits(out).any()


def test_branch_labels_and_index_describe_the_solutions():
    # each label (and BRANCH_INDEX row) says what arm.ik put in that branch, on random poses
    q = arm.random_joints(2000, seed=12)
    T = arm.fk(q)
    sol = arm.ik(T)
    assert sol.q.shape[-2] == len(BRANCH_LABELS) == len(BRANCH_INDEX)
    phi = np.arctan2(T[:, 1, 3], T[:, 0, 3])
    phi3 = np.arctan2(arm.d3, arm.d4)
    for b, label in enumerate(BRANCH_LABELS):
        shoulder, elbow, wrist = label.split("/")
        assert (
            shoulder in ("front", "back")
            and elbow in ("elbow+", "elbow-")
            and wrist in ("noflip", "flip")
        )
        assert tuple(BRANCH_INDEX[b]) == (shoulder == "back", elbow == "elbow-", wrist == "flip")
        v = sol.valid[:, b]
        assert v.sum() > 100, label
        qb = sol.q[v, b]
        # shoulder (eq. 11): back <=> theta1 is pi away from the front solution atan2(py, px)
        assert (
            angle_diff(qb[:, 0], phi[v] + (np.pi if shoulder == "back" else 0.0)).max() < 1e-12
        ), label
        # elbow (eq. 13): the sign of the root sqrt(1 - k^2) = cos(theta3 + atan2(d3, d4))
        root = np.cos(qb[:, 2] + phi3)
        assert (root >= -1e-12).all() if elbow == "elbow+" else (root <= 1e-12).all(), label
        # wrist (eqs. 18, 25): noflip has sin(theta5) >= 0, flip the opposite
        s5 = np.sin(qb[:, 4])
        assert (s5 >= -1e-12).all() if wrist == "noflip" else (s5 <= 1e-12).all(), label


def test_branch_structure():
    q = np.array([0.3, 0.2, 2.4, 0.4, -0.7, 1.1])  # the wrist near the base: all 8 branches exist
    sol = arm.ik(arm.fk(q))
    assert sol.valid.all()
    for b in range(0, 8, 2):  # eq. (25): the flip of each branch
        np.testing.assert_allclose(angle_diff(sol.q[b + 1, 3], sol.q[b, 3] + np.pi), 0, atol=1e-12)
        np.testing.assert_allclose(sol.q[b + 1, 4], -sol.q[b, 4], atol=1e-12)
        np.testing.assert_allclose(angle_diff(sol.q[b + 1, 5], sol.q[b, 5] + np.pi), 0, atol=1e-12)
        np.testing.assert_array_equal(sol.q[b + 1, :3], sol.q[b, :3])
    # shoulder: theta1 differs by pi between front and back (eq. 11)
    assert (angle_diff(sol.q[4:, 0], sol.q[:4, 0] + np.pi) < 1e-12).all()


def _pose_with_wrist_at(p, R=None):
    T = np.eye(4) if R is None else R
    T = T.copy()
    T[:3, 3] = p
    return T


def test_far_poses_have_only_the_four_front_branches():
    # wrist 0.55 m from the shoulder in front: the back reach would need rho + d1 > max reach
    lo, hi = arm.reach
    rho = arm.d1 + 0.55
    T = _pose_with_wrist_at([rho, 0.0, 0.0], rot_x(np.pi))
    sol = arm.ik(T)
    np.testing.assert_array_equal(sol.valid, [True] * 4 + [False] * 4)
    assert np.all(sol.q[4:] == 0.0)  # absent branches are zeros, never NaN
    # close to the base both shoulders reach
    sol = arm.ik(_pose_with_wrist_at([0.25, 0.1, 0.1], rot_x(np.pi)))
    assert sol.n_valid == 8


def test_branch_count_distribution_matches_geometry():
    q = arm.random_joints(20_000, seed=8)
    T = arm.fk(q)
    sol = arm.ik(T)
    p = T[:, :3, 3]
    rho = np.hypot(p[:, 0], p[:, 1])
    back = np.hypot(rho + arm.d1, p[:, 2])
    lo, hi = arm.reach
    expect_back = (back <= hi) & (back >= lo)
    np.testing.assert_array_equal(sol.valid[:, 4], expect_back)
    assert set(np.unique(sol.n_valid)) <= {4, 8} and (sol.n_valid == 4).any()


def test_out_of_reach_has_no_branch_and_says_by_how_much():
    T = _pose_with_wrist_at([1.0, 0.0, 0.2], rot_x(np.pi))
    sol = arm.ik(T)
    assert not sol.valid.any() and np.isfinite(sol.q).all()
    with pytest.raises(UnreachableError, match=r"beyond the arm's reach of 0\.578 m"):
        arm.ik_nearest(T, np.zeros(6))
    # right above the shoulder offset the front reach is too short and the back one breaks q2's
    # limit (with d1 > d2 - hypot(d3, d4) the seed arm is never "too close" on both shoulders)
    with pytest.raises(UnreachableError, match="joint limits: .*joint 2"):
        arm.ik_nearest(_pose_with_wrist_at([arm.d1 + 0.01, 0.0, 0.0]), np.zeros(6))


def test_unreachable_because_of_joint_limits_names_the_joint():
    # q5 = 150 deg is outside +-120: the pose exists but every branch breaks a limit
    q = np.array([0.2, 0.8, 1.5, 0.0, np.radians(150), 0.0])
    T = arm.fk(q)
    sol = arm.ik(T)
    assert sol.valid.any() and not sol.within_limits.any()
    with pytest.raises(UnreachableError, match="joint limits: .*joint"):
        arm.ik_nearest(T, q)
    # a batch reports which pose and how many
    q_ok = np.array([0.2, 0.7, 1.6, 0.1, 0.6, 0.3])
    far = _pose_with_wrist_at([2.0, 0, 0], rot_x(np.pi))
    with pytest.raises(UnreachableError, match=r"pose \(1,\) .* \(1 of 2 poses unreachable\)"):
        arm.ik_nearest(np.stack([arm.fk(q_ok), far]), q_ok)


def test_ik_nearest_returns_the_closest_branch():
    q = arm.random_joints(500, seed=9, margin=0.05)
    T = arm.fk(q)
    q_ref = q + 0.01
    got = arm.ik_nearest(T, q_ref)
    np.testing.assert_allclose(arm.fk(got), T, atol=1e-9)
    # the original joints are a candidate, so the answer is at least as close to q_ref ...
    d_got = ((got - q_ref) ** 2).sum(-1)
    assert (d_got <= ((q - q_ref) ** 2).sum(-1) + 1e-9).all()
    # ... and it is the original wherever the branches are well apart
    sol = arm.ik(T)
    dist = np.where(sol.within_limits, ((sol.q - q[:, None]) ** 2).sum(-1), np.inf)
    apart = np.sort(dist, axis=-1)[:, 1] > 0.1
    assert apart.mean() > 0.9
    np.testing.assert_allclose(got[apart], q[apart], atol=1e-8)


@pytest.mark.parametrize("q5", [0.0, 1e-14, -1e-13, np.pi])
def test_singular_wrist_gives_exact_finite_joints(q5):
    q = np.array([0.4, 0.5, 1.7, 0.9, q5, -0.6])
    T = arm.fk(q)
    sol = arm.ik(T)  # warnings are errors in this suite: none may be emitted
    assert sol.valid.sum() >= 4 and np.isfinite(sol.q).all()
    np.testing.assert_allclose(
        arm.fk(sol.q[sol.valid]), np.broadcast_to(T, (sol.valid.sum(), 4, 4)), atol=1e-9
    )
    # the documented choice on the singular branches: theta4 = 0 (pi once flipped)
    singular = sol.valid & (np.abs(np.sin(sol.q[..., 4])) < 1e-9)
    assert singular.sum() == 2
    np.testing.assert_allclose(np.abs(sol.q[singular][:, 3]), [0.0, np.pi], atol=0)
    # and theta4 + theta6 (or theta6 - theta4 at theta5 = pi) carries the roll
    b = sol.q[singular][0]
    roll = b[3] + b[5] if np.cos(b[4]) > 0 else b[5] - b[3]
    roll_q = q[3] + q[5] if np.cos(q5) > 0 else q[5] - q[3]
    assert angle_diff(roll, roll_q) < 1e-9


def test_theta6_from_eq21_equals_eq20_when_sin5_positive():
    """eq. (20) reads theta6 = atan2(s5 s6, s5 c6); the kit uses eq. (21)'s row 2 instead."""
    q = arm.random_joints(2000, seed=10)
    T = arm.fk(q)
    sol = arm.ik(T)
    b = sol.q[:, 0]  # front/elbow+/noflip: sin(theta5) >= 0
    keep = sol.valid[:, 0] & (np.sin(b[:, 4]) > 1e-6)
    R = T[keep, :3, :3]
    c1, s1 = np.cos(b[keep, 0]), np.sin(b[keep, 0])
    t23 = b[keep, 1] + b[keep, 2]
    c23, s23 = np.cos(t23), np.sin(t23)
    num = c1 * s23 * R[:, 0, 1] + s1 * s23 * R[:, 1, 1] - c23 * R[:, 2, 1]
    den = -c1 * s23 * R[:, 0, 0] - s1 * s23 * R[:, 1, 0] + c23 * R[:, 2, 0]
    th6_eq20 = np.arctan2(num, den)
    assert angle_diff(th6_eq20, b[keep, 5]).max() < 1e-9


@pytest.mark.slow
@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6))
def test_round_trip_property(qs):
    q = np.array(qs)
    T = arm.fk(q)
    sol = arm.ik(T)
    assert sol.valid.any()
    assert np.abs(arm.fk(sol.q[sol.valid]) - T).max() < 1e-9


def test_ik_tool_round_trip():
    q = arm.random_joints(1000, seed=11)
    T_07 = arm.fk_tool(q)
    sol = arm.ik_tool(T_07)
    assert np.abs(arm.fk_tool(sol.q) - T_07[:, None])[sol.valid].max() < 1e-9
    np.testing.assert_allclose(arm.fk_tool(arm.ik_nearest(T_07, q, tool=True)), T_07, atol=1e-9)


@pytest.mark.parametrize(
    "T, err, msg",
    [
        (np.eye(3), ShapeError, r"shape \(\.\.\., 4, 4\), got \(3, 3\)"),
        (None, ShapeError, "got None"),
        (np.full((4, 4), np.nan), NonFiniteError, "NaN"),
        (np.diag([2.0, 2.0, 2.0, 1.0]), NotARotationError, "R\\^T R differs from I"),
        (np.diag([1.0, 1.0, -1.0, 1.0]), NotARotationError, "reflection"),
        (
            trans(0.1, 0, 0) + np.eye(4) * 0 + np.array([[0, 0, 0, 0]] * 3 + [[0, 0, 0.5, 0]]),
            NotARotationError,
            "bottom row",
        ),
    ],
)
def test_ik_bad_input(T, err, msg):
    with pytest.raises(err, match=msg):
        arm.ik(T)


def test_ik_bad_pose_in_a_batch_is_located():
    T = arm.fk(arm.random_joints(5, seed=1))
    T[3, :3, :3] *= 1.1
    with pytest.raises(NotARotationError, match=r"T_06\[3\]"):
        arm.ik(T)


def test_nearest_takes_the_short_way_round_a_joint_that_spans_2pi():
    import dataclasses

    q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, np.radians(179.0)])
    q_ref = np.r_[q[:5], np.radians(-175.0)]

    def own_branch(sol):
        return int(np.argmin(np.where(sol.valid, angle_diff(sol.q, q).max(-1), np.inf)))

    # the seed arm's q6 range is exactly [-180, 180] deg: -181 deg is outside, so 179 deg stays
    sol = arm.ik(arm.fk(q))
    reps = sol.closest_representatives(q_ref)
    assert np.isclose(reps[own_branch(sol), 5], np.radians(179.0))
    assert arm.within_limits(reps[sol.within_limits]).all()
    # with q6 in [-360, 360] deg both 179 and -181 deg are inside: the one nearer -175 is taken
    wide = dataclasses.replace(
        arm, q_min=np.r_[arm.q_min[:5], -2 * np.pi], q_max=np.r_[arm.q_max[:5], 2 * np.pi]
    )
    sol = wide.ik(wide.fk(q))
    reps = sol.closest_representatives(q_ref)
    assert np.isclose(reps[own_branch(sol), 5], np.radians(-181.0))
    got = wide.ik_nearest(wide.fk(q), q_ref)
    assert np.isclose(got[5], np.radians(-181.0)) and wide.within_limits(got)
    np.testing.assert_allclose(wide.fk(got), wide.fk(q), atol=1e-9)
