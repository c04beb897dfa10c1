"""Checks of notebook 09: the grasp pose from a detection, and the IK branch quickest to reach.

>>> import numpy as np
>>> def quickest_branch(qs, ok, q_now, v_max):     # the smallest sum of squares
...     d = np.where(ok, ((qs - q_now) ** 2).sum(axis=1), np.inf)
...     return int(np.argmin(d))
>>> check_quickest_branch(quickest_branch, raise_on_fail=False).hint.split(":")[0]
'the sum of squared joint changes is not the time of the move'
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics import SEED_ARM
from labkit.sim.bench.controller import down_pose
from labkit.sim.bench.layout import DEFAULT_LAYOUT, GRASP_Z, PICK_AREA

__all__ = [
    "check_grasp_pose",
    "check_quickest_branch",
    "grasp_pose_reference",
    "quickest_branch_reference",
]

N_CASES = 16
N_BRANCH_CASES = 24
SEED = 9


# -- the grasp pose -------------------------------------------------------------------------------
def grasp_pose_reference(position, yaw):
    """:func:`labkit.sim.bench.controller.down_pose`: tool z down, tool x along the pepper's axis
    ``yaw``."""
    x, y, z = (float(v) for v in position)
    return down_pose(x, y, z, float(yaw))


def _pose(p, x_axis, y_axis, z_axis):
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x_axis, y_axis, z_axis, p
    return T


def _cs(yaw):
    return np.cos(yaw), np.sin(yaw)


@exercise(
    "09.grasp_pose",
    "grasp_pose(position, yaw): the tool pose that grasps a pepper lying on the table",
)
def check_grasp_pose(grasp_pose_student, raise_on_fail: bool | None = None):
    """Check ``grasp_pose_student(position, yaw) -> (4, 4)`` against
    :func:`labkit.sim.bench.controller.down_pose`."""
    rng = np.random.default_rng(SEED)
    x0, x1, y0, y1 = PICK_AREA
    cases = []
    for _ in range(N_CASES):
        p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1), GRASP_Z + rng.uniform(0.0, 0.14)])
        yaw = float(rng.uniform(-np.pi, np.pi))
        cases.append(Case((p, yaw), f"position = {np.round(p, 4).tolist()} m, yaw = {yaw:.4f} rad"))
    down = np.array([0.0, 0.0, -1.0])
    mistakes = [
        Mistake(
            "the tool's x axis lies along the pepper, (cos yaw, sin yaw, 0): "
            "yours lies across it, so the "
            "fingers (which close along the tool's y) would close along the pepper's length",
            predict=lambda p, yaw: _pose(
                p, [-_cs(yaw)[1], _cs(yaw)[0], 0.0], [_cs(yaw)[0], _cs(yaw)[1], 0.0], down
            ),
        ),
        Mistake(
            "the tool's z axis (the approach direction) must point down at the table, "
            "(0, 0, -1): yours "
            "points up",
            predict=lambda p, yaw: _pose(
                p,
                [_cs(yaw)[0], _cs(yaw)[1], 0.0],
                [-_cs(yaw)[1], _cs(yaw)[0], 0.0],
                [0.0, 0.0, 1.0],
            ),
        ),
        Mistake(
            "the frame is left-handed (determinant -1): "
            "with z down and x along the pepper, y = z x x = "
            "(sin yaw, -cos yaw, 0)",
            predict=lambda p, yaw: _pose(
                p, [_cs(yaw)[0], _cs(yaw)[1], 0.0], [-_cs(yaw)[1], _cs(yaw)[0], 0.0], down
            ),
        ),
        Mistake(
            "yaw is in radians already: do not convert it with np.radians",
            predict=lambda p, yaw: grasp_pose_reference(p, np.radians(yaw)),
        ),
        Mistake(
            "the rotation is right but the position is missing: put (x, y, z) in the last column",
            predict=lambda p, yaw: grasp_pose_reference(np.zeros(3), yaw),
        ),
    ]
    return run_check(
        "09.grasp_pose",
        grasp_pose_student,
        cases,
        grasp_pose_reference,
        mistakes,
        compare=close(atol=1e-9, rtol=1e-9),
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("down_pose", down_pose)],
    )


# -- the IK branch quickest to reach --------------------------------------------------------------
def _cost(qs, ok, q_now, v_max, kind="time"):
    d = np.abs(np.asarray(qs, float) - np.asarray(q_now, float))
    with np.errstate(invalid="ignore"):
        if kind == "time":
            c = (d / v_max).max(axis=-1)
        elif kind == "squares":
            c = (d**2).sum(axis=-1)
        elif kind == "max_dq":
            c = d.max(axis=-1)
        elif kind == "sum_time":
            c = (d / v_max).sum(axis=-1)
    c = np.where(np.asarray(ok, bool) & np.isfinite(c), c, np.inf)
    return c


def quickest_branch_reference(qs, ok, q_now, v_max):
    r"""Index of the branch of ``qs`` (8, 6) with ``ok`` whose synchronised move from ``q_now`` is
    shortest, :math:`\min_b \max_j |q_{bj} - q_{now,j}| / v_j`
    (:meth:`labkit.sim.bench.controller.ArmController.joints_for`)."""
    return int(np.argmin(_cost(qs, ok, q_now, v_max)))


def _branch_cases(seed: int):
    """IK branches of grasp poses over the pick area (and of any reachable pose), from home and
    from random joints.
    """
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = PICK_AREA
    out = []
    while len(out) < N_BRANCH_CASES:
        k = len(out)
        q_now = DEFAULT_LAYOUT.home if k % 2 == 0 else SEED_ARM.random_joints(1, seed=rng)[0]
        if k % 3 == 2:  # any reachable tool pose: more branches within the limits
            T = SEED_ARM.fk_tool(SEED_ARM.random_joints(1, seed=rng)[0])
        else:
            p = [rng.uniform(x0 - 0.1, x1), rng.uniform(y0, y1), GRASP_Z + rng.uniform(0.0, 0.3)]
            T = grasp_pose_reference(p, rng.uniform(-np.pi, np.pi))
        sol = SEED_ARM.ik_tool(T)
        ok = sol.within_limits
        if ok.sum() < 2:
            continue
        qs = sol.closest_representatives(q_now)
        out.append(
            Case(
                (qs, ok.copy(), np.array(q_now, float), SEED_ARM.v_max.copy()),
                f"q_now = {np.round(q_now, 3).tolist()}, "
                f"branches within the limits {np.flatnonzero(ok).tolist()}, "
                f"qs =\n{np.round(qs, 3)}",
            )
        )
    return out


@exercise(
    "09.quickest_branch",
    "quickest_branch(qs, ok, q_now, v_max): the IK branch the arm reaches soonest",
)
def check_quickest_branch(quickest_branch_student, raise_on_fail: bool | None = None):
    """Check ``quickest_branch_student(qs, ok, q_now, v_max) -> int`` on grasp poses of the
    bench.
    """
    mistakes = [
        Mistake(
            "you chose a branch outside the joint limits (ok is False there): "
            "only branches with ok "
            "count (give the others an infinite cost)",
            test=lambda got, exp, qs, ok, q, v: not bool(np.asarray(ok)[int(got)]),
        ),
        Mistake(
            "the sum of squared joint changes is not the time of the move: "
            "the joints move together, so "
            "the move lasts as long as its slowest joint, max_j |dq_j| / v_j; "
            "the sum of squares can pick "
            "the branch that reaches over the robot's back",
            predict=lambda qs, ok, q, v: int(np.argmin(_cost(qs, ok, q, v, "squares"))),
        ),
        Mistake(
            "argmax picks the slowest branch: the quickest is the argmin of the move time",
            predict=lambda qs, ok, q, v: int(
                np.argmax(np.where(np.isfinite(c := _cost(qs, ok, q, v)), c, -np.inf))
            ),
        ),
        Mistake(
            "each joint has its own speed limit: "
            "divide |dq_j| by v_max[j] before taking the largest",
            predict=lambda qs, ok, q, v: int(np.argmin(_cost(qs, ok, q, v, "max_dq"))),
        ),
        Mistake(
            "the joints move at the same time, "
            "so the move takes the largest |dq_j| / v_j, not their sum",
            predict=lambda qs, ok, q, v: int(np.argmin(_cost(qs, ok, q, v, "sum_time"))),
        ),
    ]
    return run_check(
        "09.quickest_branch",
        quickest_branch_student,
        _branch_cases(SEED + 1),
        quickest_branch_reference,
        mistakes,
        compare=close(atol=1e-9, rtol=0.0),
        raise_on_fail=raise_on_fail,
    )
