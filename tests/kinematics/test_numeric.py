"""Numeric IK (damped least squares / LM with restarts)."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError, NotARotationError
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics import rot_x


@pytest.mark.slow
def test_success_rate_on_1e4_random_reachable_poses():
    q = arm.random_joints(10_000, seed=77)
    T = arm.fk(q)
    res = arm.ik_numeric(T, seed=3)
    assert res.success_rate >= 0.999
    assert arm.within_limits(res.q).all()
    ok = res.success
    assert np.abs(arm.fk(res.q[ok]) - T[ok]).max() < 1e-8
    assert (res.pos_err[ok] <= 1e-9).all() and (res.rot_err[ok] <= 1e-9).all()


def test_never_success_for_unreachable_poses():
    rng = np.random.default_rng(0)
    T = np.broadcast_to(rot_x(np.pi), (200, 4, 4)).copy()
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    T[:, :3, 3] = direction * rng.uniform(0.7, 1.5, size=(200, 1))
    res = arm.ik_numeric(T, seed=0, max_starts=3)
    assert not res.success.any()
    assert (res.pos_err > 0.05).all()


def test_same_seed_same_bits_and_batch_independent():
    T = arm.fk(arm.random_joints(2000, seed=12))
    a = arm.ik_numeric(T, seed=5)
    b = arm.ik_numeric(T, seed=5)
    np.testing.assert_array_equal(a.q, b.q)
    # pose i's answer does not depend on the rest of the batch (serial vs parallel loop too)
    c = arm.ik_numeric(T[:7], seed=5)
    np.testing.assert_array_equal(c.q, a.q[:7])


@pytest.mark.slow
def test_warm_start_converges_to_the_nearby_branch_quickly():
    q = arm.random_joints(500, seed=13, margin=0.1)
    q = q[np.abs(np.sin(q[:, 4])) > 0.2]
    # keep poses whose other branches are well away from this one (not near k = +-1, eq. 13)
    sol = arm.ik(arm.fk(q))
    dist = np.where(sol.valid, ((sol.q - q[:, None]) ** 2).sum(-1), np.inf)
    q = q[np.sort(dist, axis=-1)[:, 1] > 0.1]
    assert len(q) > 300
    res = arm.ik_numeric(arm.fk(q), q0=q + 0.02, seed=0)
    assert res.success.all()
    np.testing.assert_allclose(res.q, q, atol=1e-7)
    assert (res.starts == 1).all() and np.median(res.iterations) <= 6


def test_tool_poses():
    q = arm.random_joints(200, seed=14)
    res = arm.ik_numeric(arm.fk_tool(q), tool=True, seed=0)
    assert res.success_rate >= 0.99
    np.testing.assert_allclose(
        arm.fk_tool(res.q[res.success]), arm.fk_tool(q)[res.success], atol=1e-8
    )


def test_bad_arguments():
    with pytest.raises(ConfigurationError):
        arm.ik_numeric(np.eye(4), max_starts=0)
    with pytest.raises(NotARotationError):
        arm.ik_numeric(3 * np.eye(4))
