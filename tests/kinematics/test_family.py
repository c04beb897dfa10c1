"""Closed-form IK for every arm of the paper's family (detected from the table): all 8 branches
correct by FK; NoClosedFormError for the other arms."""

import math

import numpy as np
import pytest

from labkit.errors import ConfigurationError, NoClosedFormError, UnreachableError
from labkit.kinematics import SEED_ARM, SerialArm, matrix_from_rotvec, models, wrap_angle
from labkit.kinematics.family import detect, paper_arm, why_not

H = math.pi / 2


def random_pose(rng):
    T = np.eye(4)
    T[:3, :3] = matrix_from_rotvec(rng.normal(size=3))
    T[:3, 3] = rng.normal(size=3) * 0.2
    return T


def irb_like(rng):
    """An IRB 140-shaped standard-DH table with random lengths, zero offsets, base and tool."""
    a1, d1, a2, a3, d4, d6 = rng.uniform(0.05, 0.6, size=6)
    off = rng.uniform(-math.pi, math.pi, size=6)
    rows = [
        dict(a=a1, alpha=-H, d=d1, offset=off[0]),
        dict(a=a2, alpha=0.0, d=0.0, offset=off[1]),
        dict(a=a3, alpha=-H, d=0.0, offset=off[2]),
        dict(a=0.0, alpha=H, d=d4, offset=off[3]),
        dict(a=0.0, alpha=-H, d=0.0, offset=off[4]),
        dict(a=0.0, alpha=0.0, d=d6, offset=off[5]),
    ]
    return SerialArm.from_dh(
        rows, convention="standard", base=random_pose(rng), tool=random_pose(rng), name="irb_like"
    )


def paper_like(rng):
    """The paper's modified table with random lengths, offsets and mirrored twists."""
    d = rng.uniform(0.05, 0.5, size=4)
    arm = paper_arm(*d)
    rows = [r.as_dict() for r in arm.rows]
    for r in rows:
        r["offset"] += float(rng.uniform(-1, 1))
    rows[4]["alpha"] = -rows[4]["alpha"]  # the other wrist twist
    return SerialArm.from_dh(rows, base=random_pose(rng), name="paper_like")


def family_arms():
    rng = np.random.default_rng(2024)
    return [
        SerialArm.from_dict(SEED_ARM.to_dict()),
        models.get("irb140"),
        models.get("irb120"),
        irb_like(rng),
        irb_like(rng),
        paper_like(rng),
    ]


@pytest.mark.parametrize("arm", family_arms(), ids=lambda a: a.name)
def test_every_branch_is_correct_and_the_true_one_is_found(arm):
    assert detect(arm) is not None and why_not(arm) == ""
    wide = SerialArm.from_dh(
        arm.to_dict()["rows"],
        convention=arm.convention,
        base=arm.base,
        tool=arm.tool,
        q_min=np.full(6, -np.pi),
        q_max=np.full(6, np.pi),
    )
    q = wide.random_joints(400, seed=3)
    T = wide.fk(q)
    sol = wide.ik(T)
    assert sol.q.shape == (400, 8, 6)
    n = sol.n_valid
    assert (n >= 4).all() and (n % 2 == 0).all()
    assert (n == 8).any()
    # every valid branch reproduces the pose (an independent check of the kernel's own)
    Tb = wide.fk(sol.q)
    err = np.abs(Tb - T[:, None])[..., :3, :].max(axis=(-1, -2))
    assert err[sol.valid].max() < 1e-9
    # the joints the pose came from are among the branches
    d = np.abs(wrap_angle(sol.q - q[:, None])).max(axis=-1)
    assert (np.where(sol.valid, d, np.inf).min(axis=-1) < 1e-7).all()
    # tool poses and the nearest branch
    sol_t = wide.ik_tool(wide.fk_tool(q[:50]))
    assert (
        np.abs(
            wide.fk_tool(sol_t.q[sol_t.valid])
            - np.repeat(wide.fk_tool(q[:50]), sol_t.n_valid, axis=0)
        ).max()
        < 1e-9
    )
    near = wide.ik_nearest(T[:50], q[:50] + 0.01)
    np.testing.assert_allclose(wrap_angle(near - q[:50]), 0.0, atol=1e-7)


def test_wrong_branches_are_never_valid():
    # a non-family arm made to look like one (the Puma's lateral offset) is refused, and a
    # family arm's out-of-reach poses have no valid branch
    arm = models.get("irb140")
    T = arm.fk(np.zeros(6))
    T[:3, 3] = [2.0, 0.0, 0.5]
    sol = arm.ik(T)
    assert not sol.valid.any()
    with pytest.raises(UnreachableError):
        arm.ik_nearest(T, np.zeros(6))


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_other_arms_have_no_closed_form(name):
    arm = models.get(name)
    assert detect(arm) is None and why_not(arm)
    for f in (arm.ik, arm.ik_tool):
        with pytest.raises(NoClosedFormError, match="ik_numeric") as exc:
            f(np.eye(4))
        assert isinstance(exc.value, ConfigurationError)
    with pytest.raises(NoClosedFormError):
        arm.ik_nearest(np.eye(4), np.zeros(arm.n))


def test_seed_arm_keeps_its_own_closed_form_and_agrees():
    # SEED_ARM (an Arm) keeps its kernel and branch order; the detected solver agrees with it
    seed = SerialArm.from_dict(SEED_ARM.to_dict())
    q = SEED_ARM.random_joints(200, seed=1)
    T = SEED_ARM.fk(q)
    a, b = SEED_ARM.ik(T), seed.ik(T)
    np.testing.assert_array_equal(a.valid, b.valid)
    np.testing.assert_allclose(wrap_angle(a.q - b.q)[a.valid], 0.0, atol=1e-12)


def test_bad_poses_raise_typed_errors():
    from labkit.errors import NonFiniteError, NotARotationError, ShapeError

    arm = models.get("irb140")
    with pytest.raises(NotARotationError):
        arm.ik(2 * np.eye(4))
    with pytest.raises(NonFiniteError):
        arm.ik(np.full((4, 4), np.nan))
    with pytest.raises(ShapeError):
        arm.ik(np.eye(3))


def test_the_fk_check_rejects_every_branch_of_a_wrong_map():
    # the kernel's FK check of each branch is what keeps a wrong branch from being flagged valid:
    # with the map deliberately off (one joint's zero shift by 1 mrad, B or F by 1 um) the closed
    # form still returns 8 branches, and the check must reject every one of them
    import dataclasses

    arm = models.get("irb140")
    good = detect(arm)
    q = arm.random_joints(200, seed=5)
    T = arm.fk(q)
    assert good.ik(T).valid.any(axis=-1).all()
    wrong = []
    for j in range(6):
        q_star = good.q_star.copy()
        q_star[j] += 1e-3
        wrong.append(dataclasses.replace(good, q_star=q_star))
    for field in ("B", "F"):
        M = getattr(good, field).copy()
        M[1, 3] += 1e-6
        wrong.append(dataclasses.replace(good, **{field: M}))
    for solver in wrong:
        for poses in (T, T[0]):  # the batch kernel and the one-pose kernel
            sol = solver.ik(poses)
            assert not sol.valid.any() and not sol.within_limits.any()
            assert (sol.q == 0.0).all()


@pytest.mark.parametrize("arm", [SEED_ARM, SerialArm.from_dict(SEED_ARM.to_dict())], ids=str)
def test_wrist_on_the_first_axis_with_a_negative_zero(arm):
    # the wrist centre on z0 (theta1 free) given as x = -0.0: atan2(0, -0.0) = pi, so theta1 and
    # the cosine the other joints are solved with must come from the same choice
    for x in (0.0, -0.0):
        T = np.eye(4)
        T[:3, 3] = [x, 0.0, 0.35]
        sol = arm.ik(T)
        assert sol.n_valid == 8
        np.testing.assert_allclose(
            arm.fk(sol.q[sol.valid]), np.broadcast_to(T, (8, 4, 4)), atol=1e-9
        )


@pytest.mark.parametrize("arm", [SEED_ARM, models.get("irb140")], ids=lambda a: a.name)
def test_one_pose_and_batch_paths_agree(arm):
    # a single pose has its own outer kernel (no reshapes); the per-pose code is the batch's
    q = arm.random_joints(40, seed=11)
    T = arm.fk(q)
    batch = arm.ik(T)
    for i in range(len(T)):
        for Ti in (T[i], np.asfortranarray(T[i]), T[i].tolist()):
            one = arm.ik(Ti)
            assert one.q.shape == (8, 6) and one.valid.shape == (8,)
            np.testing.assert_array_equal(one.q, batch.q[i])
            np.testing.assert_array_equal(one.valid, batch.valid[i])
            np.testing.assert_array_equal(one.within_limits, batch.within_limits[i])
    tool = arm.ik_tool(arm.fk_tool(q[0]))
    assert tool.valid.any()
    np.testing.assert_allclose(arm.fk_tool(tool.q[tool.valid]) - arm.fk_tool(q[0]), 0.0, atol=1e-9)
