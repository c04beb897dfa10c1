"""SerialArm: FK against an independent DH product, fk_all, Jacobian against finite
differences, manipulability, numeric IK (7R nearest q0), files, and errors naming row and field."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from labkit.errors import ConfigurationError, NoClosedFormError, ShapeError
from labkit.kinematics import SEED_ARM, SerialArm, matrix_from_rotvec, models, rotvec_from_matrix


def dh_modified(a, alpha, d, theta):
    """Craig: Rx(alpha) Dx(a) Rz(theta) Dz(d), multiplied out from the four factors."""
    Rx = np.array(
        [
            [1, 0, 0, 0],
            [0, np.cos(alpha), -np.sin(alpha), 0],
            [0, np.sin(alpha), np.cos(alpha), 0],
            [0, 0, 0, 1],
        ]
    )
    Rz = np.array(
        [
            [np.cos(theta), -np.sin(theta), 0, 0],
            [np.sin(theta), np.cos(theta), 0, 0],
            [0, 0, 1, 0],
            [0, 0, 0, 1],
        ]
    )
    Dx, Dz = np.eye(4), np.eye(4)
    Dx[0, 3], Dz[2, 3] = a, d
    return Rx @ Dx @ Rz @ Dz


def dh_standard(a, alpha, d, theta):
    """Denavit-Hartenberg: Rz(theta) Dz(d) Dx(a) Rx(alpha), the closed-form matrix."""
    ct, st_, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st_ * ca, st_ * sa, a * ct],
            [st_, ct * ca, -ct * sa, a * st_],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def random_pose(rng):
    T = np.eye(4)
    T[:3, :3] = matrix_from_rotvec(rng.normal(size=3))
    T[:3, 3] = rng.normal(size=3) * 0.3
    return T


def random_arm(rng, n, convention, prismatic=True, base_tool=True):
    rows = []
    for _ in range(n):
        joint = "P" if prismatic and rng.random() < 0.3 else "R"
        row = dict(
            a=float(rng.normal() * 0.3),
            alpha=float(rng.uniform(-3, 3)),
            d=float(rng.normal() * 0.3),
            offset=float(rng.uniform(-1, 1)),
            joint=joint,
        )
        if joint == "P":
            row["theta"] = float(rng.uniform(-3, 3))
        rows.append(row)
    kw = dict(base=random_pose(rng), tool=random_pose(rng)) if base_tool else {}
    return SerialArm.from_dh(rows, convention=convention, **kw), rows, kw


def reference_fk(rows, convention, q, base=np.eye(4), tool=None):
    link = dh_standard if convention == "standard" else dh_modified
    T = base.copy()
    for r, x in zip(rows, q):
        if r.get("joint", "R") == "R":
            T = T @ link(r["a"], r["alpha"], r["d"], x + r.get("offset", 0.0))
        else:
            T = T @ link(r["a"], r["alpha"], r["d"] + x + r.get("offset", 0.0), r.get("theta", 0))
    return T if tool is None else T @ tool


@pytest.mark.parametrize("convention", ["modified", "standard"])
@pytest.mark.parametrize("n", [1, 2, 6, 7, 9])
def test_fk_equals_independent_dh_product(convention, n):
    rng = np.random.default_rng(n)
    arm, rows, kw = random_arm(rng, n, convention)
    q = rng.uniform(-2, 2, size=(20, n))
    T = arm.fk(q)
    Tt = arm.fk_tool(q)
    for i in range(20):
        np.testing.assert_allclose(
            T[i], reference_fk(rows, convention, q[i], kw["base"]), atol=1e-13
        )
        np.testing.assert_allclose(
            Tt[i], reference_fk(rows, convention, q[i], kw["base"], kw["tool"]), atol=1e-13
        )
    np.testing.assert_allclose(arm.fk_reference(q, tool=True), Tt, atol=1e-13)
    assert arm.fk(q.reshape(4, 5, n)).shape == (4, 5, 4, 4)
    assert arm.fk(q[0]).shape == (4, 4)


def test_conventions_differ_and_prismatic_moves_along_z():
    rows = [dict(a=0.5, alpha=0.7, d=0.2)]
    q = np.array([0.3])
    assert not np.allclose(
        SerialArm.from_dh(rows).fk(q), SerialArm.from_dh(rows, convention="standard").fk(q)
    )
    slide = SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.1, joint="P", theta=0.5)])
    np.testing.assert_allclose(slide.fk([0.25])[:3, 3], [0.0, 0.0, 0.35], atol=1e-15)
    np.testing.assert_allclose(slide.fk([0.25])[:2, 0], [np.cos(0.5), np.sin(0.5)], atol=1e-15)


@pytest.mark.parametrize("convention", ["modified", "standard"])
def test_fk_all_frames_are_the_truncated_chains(convention):
    rng = np.random.default_rng(3)
    arm, rows, kw = random_arm(rng, 7, convention)
    q = rng.uniform(-2, 2, size=(5, 7))
    F = arm.fk_all(q)
    assert F.shape == (5, 8, 4, 4)
    np.testing.assert_allclose(F[:, 0], np.broadcast_to(arm.base, (5, 4, 4)))
    np.testing.assert_allclose(F[:, -1], arm.fk(q), atol=1e-14)
    for k in range(1, 7):
        part = SerialArm.from_dh(rows[:k], convention=convention, base=kw["base"])
        np.testing.assert_allclose(F[:, k], part.fk(q[:, :k]), atol=1e-13)


def numeric_jacobian(arm, q, tool, h=1e-6):
    J = np.zeros((6, arm.n))
    f = arm.fk_tool if tool else arm.fk
    T0 = f(q)
    for j in range(arm.n):
        dq = np.zeros(arm.n)
        dq[j] = h
        Tp, Tm = f(q + dq), f(q - dq)
        J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, j] = (
            rotvec_from_matrix(Tp[:3, :3] @ T0[:3, :3].T)
            - rotvec_from_matrix(Tm[:3, :3] @ T0[:3, :3].T)
        ) / (2 * h)
    return J


@pytest.mark.parametrize("convention", ["modified", "standard"])
@pytest.mark.parametrize("tool", [False, True])
def test_jacobian_matches_finite_differences(convention, tool):
    rng = np.random.default_rng(11)
    arm, _, _ = random_arm(rng, 7, convention)
    assert set(arm.joint_types) == {"R", "P"}
    for q in rng.uniform(-2, 2, size=(5, 7)):
        J = arm.jacobian(q, tool=tool)
        np.testing.assert_allclose(J, numeric_jacobian(arm, q, tool), atol=1e-7)
        R = (arm.fk_tool(q) if tool else arm.fk(q))[:3, :3]
        Je = arm.jacobian(q, tool=tool, frame="end")
        np.testing.assert_allclose(Je[:3], R.T @ J[:3], atol=1e-13)
        np.testing.assert_allclose(Je[3:], R.T @ J[3:], atol=1e-13)
    assert arm.jacobian(rng.uniform(size=(2, 3, 7))).shape == (2, 3, 6, 7)


def test_manipulability_vanishes_at_the_straight_wrist():
    arm = SerialArm.from_dict(SEED_ARM.to_dict())
    q = np.array([0.3, 0.6, 1.9, 0.4, 0.0, 1.1])  # q5 = 0: axes 4 and 6 aligned
    assert arm.manipulability(q) < 1e-12
    q[4] = 0.7
    assert arm.manipulability(q) > 1e-3
    planar = SerialArm.from_dh([dict(a=1.0, alpha=0.0, d=0.0)] * 2, convention="standard")
    # planar 2R: the xy rows of J give |a1 a2 sin q2|; 'trans' (x, y, z) is singular always
    J = planar.jacobian([0.2, 0.9])[:2]
    assert np.sqrt(np.linalg.det(J @ J.T)) == pytest.approx(abs(np.sin(0.9)))
    assert planar.manipulability([0.2, 0.9], axes="trans") < 1e-12


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_ik_numeric_round_trips(name):
    arm = models.get(name)
    q = arm.random_joints(300, seed=4)
    T = arm.fk(q)
    res = arm.ik_numeric(T, seed=2)
    assert res.success_rate >= 0.99
    assert arm.within_limits(res.q).all()
    np.testing.assert_allclose(arm.fk(res.q[res.success]), T[res.success], atol=1e-8)
    rt = arm.ik_numeric(arm.fk_tool(q[:50]), tool=True, seed=2)
    np.testing.assert_allclose(
        arm.fk_tool(rt.q[rt.success]), arm.fk_tool(q[:50])[rt.success], atol=1e-8
    )


def test_ik_numeric_arm_with_prismatic_joint():
    arm = SerialArm.from_dh(
        [
            dict(a=0.0, alpha=0.0, d=0.3),
            dict(a=0.4, alpha=0.0, d=0.0),
            dict(a=0.3, alpha=math.pi, d=0.0, joint="P"),
            dict(a=0.0, alpha=0.0, d=0.0),
        ],
        convention="standard",
        q_max=[math.pi, math.pi, 0.2, math.pi],
        name="scara",
    )
    q = arm.random_joints(100, seed=1)
    res = arm.ik_numeric(arm.fk(q), seed=0)
    assert res.success.all()
    np.testing.assert_allclose(arm.fk(res.q), arm.fk(q), atol=1e-8)


def test_redundant_ik_is_the_solution_nearest_q0():
    arm = models.get("panda")
    q = arm.random_joints(60, seed=9, margin=0.3)
    q0 = q + 0.05
    res = arm.ik_numeric(arm.fk(q), q0=q0)
    assert res.success.all()
    # nearest on the self-motion manifold: no null-space component of q0 - q left, and no
    # farther from q0 than the joints the poses came from
    J = arm.jacobian(res.q)
    N = np.eye(7) - np.linalg.pinv(J) @ J
    grad = np.linalg.norm(np.einsum("nij,nj->ni", N, q0 - res.q), axis=-1)
    assert np.median(grad) < 1e-8 and (grad < 1e-5).mean() >= 0.95
    assert (np.linalg.norm(res.q - q0, axis=-1) <= np.linalg.norm(q - q0, axis=-1) + 1e-9).all()
    off = arm.ik_numeric(arm.fk(q[:10]), q0=q0[:10], nearest=False)
    assert off.success.all()


def test_redundant_ik_without_q0_is_nearer_the_limits_centre_than_plain_lm():
    arm = models.get("panda")
    T = arm.fk(arm.random_joints(40, seed=4))
    mid = (arm.q_min + arm.q_max) / 2
    res = arm.ik_numeric(T, seed=2)
    plain = arm.ik_numeric(T, seed=2, nearest=False)
    assert res.success.all() and plain.success.all()
    d_res = np.linalg.norm(res.q - mid, axis=-1)
    d_plain = np.linalg.norm(plain.q - mid, axis=-1)
    assert (d_res <= d_plain + 1e-9).mean() >= 0.9 and d_res.mean() < d_plain.mean() - 0.1
    # and it is the nearest point of its self-motion manifold: no null-space pull left
    J = arm.jacobian(res.q)
    N = np.eye(7) - np.linalg.pinv(J) @ J
    pull = np.linalg.norm(np.einsum("nij,nj->ni", N, mid - res.q), axis=-1)
    assert np.median(pull) < 1e-6


def test_random_joints_and_limits():
    arm = models.get("panda")
    assert arm.random_joints(seed=1).shape == (7,)
    q = arm.random_joints(50, seed=1)
    assert q.shape == (50, 7) and arm.within_limits(q).all()
    q[0, 3] = 0.5  # q4 of the Panda stays below -0.07 rad
    assert not arm.within_limits(q[0])


def test_defaults_and_read_only():
    arm = SerialArm.from_dh([dict(a=0, alpha=0, d=0), dict(a=0, alpha=0, d=0, joint="P")])
    np.testing.assert_array_equal(arm.q_min, [-np.pi, 0.0])
    np.testing.assert_array_equal(arm.q_max, [np.pi, 1.0])
    np.testing.assert_array_equal(arm.base, np.eye(4))
    with pytest.raises(ValueError):
        arm.base[0, 0] = 2.0
    with pytest.raises(ConfigurationError):
        arm.name = "other"
    assert arm.rows[1].joint == "P" and arm.n == 2


def test_to_dict_round_trips_through_json_and_yaml(tmp_path):
    rng = np.random.default_rng(5)
    arm, _, _ = random_arm(rng, 7, "standard")
    d = arm.to_dict()
    (tmp_path / "arm.json").write_text(json.dumps(d))
    back = SerialArm.from_file(tmp_path / "arm.json")
    q = rng.uniform(-1, 1, size=(4, 7))
    np.testing.assert_array_equal(back.fk_tool(q), arm.fk_tool(q))
    assert back.to_dict() == d
    yaml = pytest.importorskip("yaml")
    (tmp_path / "arm.yaml").write_text(yaml.safe_dump(d))
    np.testing.assert_array_equal(SerialArm.from_file(tmp_path / "arm.yaml").fk(q), arm.fk(q))
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ConfigurationError, match="not valid JSON"):
        SerialArm.from_file(tmp_path / "bad.json")
    with pytest.raises(ConfigurationError, match="cannot read"):
        SerialArm.from_file(tmp_path / "missing.yaml")
    (tmp_path / "typo.json").write_text(json.dumps({**d, "convnetion": "standard"}))
    with pytest.raises(ConfigurationError, match="convnetion"):
        SerialArm.from_file(tmp_path / "typo.json")


GOOD = [
    dict(a=0.0, alpha=0.0, d=0.1),
    dict(a=0.3, alpha=1.5, d=0.0, offset=0.2),
    dict(a=0.2, alpha=0.0, d=0.0, joint="P"),
]


@pytest.mark.parametrize(
    "row, match",
    [
        ({"alpha": 0.0, "d": 0.0}, "row 2 is missing 'a'"),
        ({"a": np.nan, "alpha": 0.0, "d": 0.0}, "row 2: a must be a finite"),
        ({"a": 0.0, "alpha": np.inf, "d": 0.0}, "row 2: alpha must be a finite"),
        ({"a": 0.0, "alpha": 0.0, "d": "x"}, "row 2: d must be a number"),
        ({"a": 0.0, "alpha": 0.0, "d": 0.0, "joint": "S"}, "row 2: joint must be"),
        ({"a": 0.0, "alpha": 0.0, "d": 0.0, "theta": 0.3}, "row 2: theta is fixed only"),
        ({"a": 0.0, "alpha": 0.0, "d": 0.0, "alfa": 0.3}, "row 2 has unknown key 'alfa'"),
        ([0.0, 0.0, 0.0], "row 2 must be a mapping"),
    ],
)
def test_bad_rows_name_row_and_field(row, match):
    rows = [GOOD[0], row, GOOD[2]]
    with pytest.raises(ConfigurationError, match=match):
        SerialArm.from_dh(rows)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"convention": "craig"}, "convention must be"),
        ({"q_min": [0.0, 0.0]}, "q_min must have one entry per joint"),
        ({"q_min": [0.0, 1.0, 0.0], "q_max": [1.0, 0.5, 1.0]}, "joint 2: q_min"),
        ({"q_max": [1.0, np.nan, 1.0]}, r"q_max\[1\] \(joint 2\)"),
        ({"base": np.eye(3)}, "base must be a rigid 4 x 4 pose"),
        ({"tool": 2 * np.eye(4)}, "tool must be a rigid 4 x 4 pose"),
        ({"base": np.zeros((2, 4, 4))}, "base must be"),
        ({"name": ""}, "name must be"),
    ],
)
def test_bad_arguments(kw, match):
    with pytest.raises(ConfigurationError, match=match):
        SerialArm.from_dh(GOOD, **kw)


def test_bad_tables():
    for rows in ([], "a=0", {"a": 0}, None):
        with pytest.raises(ConfigurationError):
            SerialArm.from_dh(rows)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    row=st.integers(0, 2),
    field=st.sampled_from(["a", "alpha", "d", "offset", "joint"]),
    bad=st.sampled_from([float("nan"), float("inf"), 1e300, "1", None, [1.0], "Q"]),
)
def test_any_bad_field_is_named(row, field, bad):
    rows = [dict(r) for r in GOOD]
    rows[row][field] = bad
    if field == "joint" and bad == "1":
        bad = "Q"
        rows[row][field] = bad
    with pytest.raises(ConfigurationError) as exc:
        SerialArm.from_dh(rows)
    assert f"row {row + 1}" in str(exc.value)
    assert field in str(exc.value)


def test_bad_joint_vectors_are_shape_errors():
    arm = models.get("panda")
    for f in (arm.fk, arm.fk_tool, arm.fk_all, arm.jacobian, arm.within_limits, arm.manipulability):
        with pytest.raises(ShapeError, match=r"\(\.\.\., 7\)"):
            f(np.zeros(6))
    with pytest.raises(ShapeError):
        arm.ik_numeric(arm.fk(np.zeros(7) - 0.5), q0=np.zeros(6))
    with pytest.raises(NoClosedFormError, match="ik_numeric"):
        arm.ik(np.eye(4))


def test_kernels_cache_outside_the_package():
    import os

    import labkit
    from labkit.kinematics import _kernels, closed_form, family, numeric

    pkg = os.path.dirname(labkit.__file__)
    for disp in (
        _kernels._fk_batch_serial,
        numeric._lm_batch_parallel,
        closed_form._ik_batch_serial,
        family._family_serial,
    ):
        path = disp._cache._cache_path
        assert os.path.commonpath([path, _kernels.CACHE_DIR]) == _kernels.CACHE_DIR
        assert not path.startswith(pkg)


def test_the_kernel_cache_is_keyed_by_every_kernel_source(tmp_path, monkeypatch):
    import os
    import shutil

    import labkit
    from labkit.kinematics import _kernels

    here = _kernels.sources_fingerprint()
    assert os.path.basename(_kernels.CACHE_DIR) == "kernels-" + here
    # a copy of the sources: the same fingerprint; one callee changed: another one
    root = tmp_path / "labkit"
    for rel in _kernels.KERNEL_SOURCES:
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(os.path.join(os.path.dirname(labkit.__file__), rel), root / rel)
    fake = root / "kinematics" / "_kernels.py"
    monkeypatch.setattr(_kernels, "__file__", str(fake))
    assert _kernels.sources_fingerprint() == here
    fake.write_text(fake.read_text() + "\n# a change to a callee\n")
    assert _kernels.sources_fingerprint() != here


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("d1", -0.1, "d1 must be a length"),
        ("d3", float("nan"), "d3 must be a length"),
        ("d2", 0.0, "d2 and hypot"),
        ("q_min", [0.0] * 5, "q_min must be 6 finite numbers"),
        ("v_max", [0.0] * 6, "v_max and a_max must be positive"),
    ],
)
def test_arm_bad_field_is_a_configuration_error_naming_it(field, value, match):
    """Arm's own fields are configuration, not joint values: ConfigurationError, never
    JointLimitError (issue 14)."""
    import dataclasses

    from labkit.errors import JointLimitError

    with pytest.raises(ConfigurationError, match=match) as info:
        dataclasses.replace(SEED_ARM, **{field: value})
    assert not isinstance(info.value, JointLimitError)
