"""Checks of notebook 03: closed-form inverse kinematics (eqs. 11, 13 and 25)."""

from __future__ import annotations

import math

import numpy as np

from labkit.checks._core import Case, Mistake, close_angles, exercise, run_check
from labkit.kinematics import SEED_ARM
from labkit.kinematics.rotations import wrap_angle

__all__ = [
    "check_theta1",
    "check_theta3",
    "check_wrist_flip",
    "theta1_reference",
    "theta3_reference",
]

N_CASES = 24
SEED = 3
ANGLE_TOL = 1e-7


def theta1_reference(px, py):
    """Eq. (11): ``[phi, phi - pi]`` with ``phi = atan2(py, px)`` (front, then back shoulder)."""
    phi = math.atan2(py, px)
    return np.array([phi, phi - math.pi])


def _theta3_with(
    p, theta1, arm, *, d1_sign=1.0, phi_args=None, swap_atan=False, two=2.0, order=(1.0, -1.0)
):
    px, py, pz = (float(v) for v in p)
    c1, s1 = math.cos(theta1), math.sin(theta1)
    a = c1 * px + s1 * py - d1_sign * arm.d1
    b = pz
    rho = arm.d2 * math.hypot(arm.d3, arm.d4)
    k = (a * a + b * b - arm.d2**2 - arm.d3**2 - arm.d4**2) / (two * rho)
    root = np.sqrt(1.0 - k * k)  # NaN beyond reach, as the mistaken code gives
    y, x = phi_args(arm) if phi_args else (arm.d3, arm.d4)
    phi = math.atan2(y, x)
    if swap_atan:
        return np.array([np.arctan2(sg * root, k) - phi for sg in order])
    return np.array([np.arctan2(k, sg * root) - phi for sg in order])


def theta3_reference(p, theta1, arm=SEED_ARM):
    """Eq. (13): ``theta3 = atan2(k, +-sqrt(1 - k^2)) - atan2(d3, d4)``, the + root first.

    ``p`` is the wrist centre (the position of ``T_06``), ``theta1`` one of eq. (11)'s values.
    """
    return _theta3_with(p, theta1, arm)


def _theta3_cases(arm=SEED_ARM):
    rng = np.random.default_rng(SEED)
    out = []
    while len(out) < N_CASES:
        q = arm.random_joints(1, seed=rng)[0]
        p = arm.fk(q)[:3, 3]
        for th1 in theta1_reference(p[0], p[1]):
            c1, s1 = math.cos(th1), math.sin(th1)
            a = c1 * p[0] + s1 * p[1] - arm.d1
            k = (a * a + p[2] ** 2 - arm.d2**2 - arm.d3**2 - arm.d4**2) / (
                2 * arm.d2 * math.hypot(arm.d3, arm.d4)
            )
            if abs(k) < 0.999 and len(out) < N_CASES:
                out.append(
                    Case(
                        (p.copy(), float(th1), arm),
                        f"p = {np.round(p, 4).tolist()} m, theta1 = {th1:.4f} rad",
                    )
                )
    return out


def _only_phi(g, e, px, py):
    g = np.ravel(np.asarray(g, float))
    phi = math.atan2(py, px)
    d = wrap_angle(g - phi)
    return g.size >= 1 and np.all(np.abs(d) < ANGLE_TOL)


@exercise("03.theta1", "theta1(px, py): the two shoulder angles of eq. (11)")
def check_theta1(theta1_student, raise_on_fail: bool | None = None):
    """Check ``theta1_student(px, py) -> [theta1_front, theta1_back]`` against eq. (11)."""
    rng = np.random.default_rng(SEED)
    pts = [(0.4, 0.1), (-0.3, 0.2), (-0.2, -0.25), (0.1, -0.4)] + [
        tuple(rng.uniform(-0.5, 0.5, 2)) for _ in range(N_CASES - 4)
    ]
    cases = [Case((float(x), float(y)), f"px = {x:.4f}, py = {y:.4f}") for x, y in pts]
    mistakes = [
        Mistake(
            "theta1 = phi - pi branch missing: eq. (11) has two solutions, theta1 = phi and "
            "theta1 = phi - pi (the arm reaching over its back); return both, front first",
            test=lambda g, e, x, y: _only_phi(g, e, x, y),
        ),
        Mistake(
            "atan2 takes (y, x): phi = atan2(py, px), not atan2(px, py)",
            predict=lambda x, y: theta1_reference(y, x),
        ),
        Mistake(
            "np.arctan(py / px) loses the quadrant (px < 0 gives the back solution): "
            "use np.arctan2(py, px)",
            predict=lambda x, y: np.array([math.atan(y / x), math.atan(y / x) - math.pi]),
        ),
        Mistake(
            "the order is [front, back]: first theta1 = phi, then phi - pi",
            predict=lambda x, y: theta1_reference(x, y)[::-1],
        ),
        Mistake(
            "the angles are in radians: do not convert with np.degrees",
            predict=lambda x, y: np.degrees(theta1_reference(x, y)),
        ),
    ]
    return run_check(
        "03.theta1",
        theta1_student,
        cases,
        theta1_reference,
        mistakes,
        compare=close_angles(ANGLE_TOL),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


@exercise("03.theta3", "theta3(p, theta1, arm): the two elbow angles of eq. (13)")
def check_theta3(theta3_student, raise_on_fail: bool | None = None):
    """Check ``theta3_student(p, theta1, arm) -> [elbow+, elbow-]`` against eq. (13)."""
    mistakes = [
        Mistake(
            "theta3 is on the other sign branch: the first value takes the +sqrt(1 - k^2) root "
            "of eq. (13) (elbow+), the second the -sqrt root",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, order=(-1.0, 1.0)),
        ),
        Mistake(
            "you used atan2(d4, d3) instead of atan2(d3, d4): in eq. (13) d2 d3 = rho sin(phi) and "
            "d2 d4 = rho cos(phi)",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, phi_args=lambda a: (a.d4, a.d3)),
        ),
        Mistake(
            "a = c1 px + s1 py - d1 (eq. 12): you forgot to subtract the shoulder offset d1",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, d1_sign=0.0),
        ),
        Mistake(
            "a = c1 px + s1 py - d1 (eq. 12): you added d1 instead of subtracting it",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, d1_sign=-1.0),
        ),
        Mistake(
            "theta3 = atan2(k, +-sqrt(1 - k^2)) - phi: k is the sine, the first argument of atan2",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, swap_atan=True),
        ),
        Mistake(
            "k = [a^2 + b^2 - d2^2 - d3^2 - d4^2] / (2 rho): you forgot the factor 2",
            predict=lambda p, t, arm: _theta3_with(p, t, arm, two=1.0),
        ),
        Mistake(
            "operator precedence: `... / 2 * rho` divides by 2 and then multiplies by rho; "
            "write k = (...) / (2 * rho)",
            predict=lambda p, t, arm: _theta3_with(
                p, t, arm, two=2.0 / (arm.d2 * math.hypot(arm.d3, arm.d4)) ** 2
            ),
        ),
    ]
    return run_check(
        "03.theta3",
        theta3_student,
        _theta3_cases(),
        theta3_reference,
        mistakes,
        compare=close_angles(ANGLE_TOL),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


def wrist_flip_reference(q):
    """Eq. (25): ``(theta4 + pi, -theta5, theta6 + pi)``, joints 1-3 unchanged."""
    q = np.asarray(q, float).copy()
    q[3] += math.pi
    q[4] = -q[4]
    q[5] += math.pi
    return q


def _flip_with(d4, s5, d6, degrees=False):
    def predict(q):
        q = np.asarray(q, float).copy()
        step = 180.0 if degrees else math.pi
        q[3] += d4 * step
        q[4] *= s5
        q[5] += d6 * step
        return q

    return predict


@exercise("03.wrist_flip", "wrist_flip(q): the other wrist solution of eq. (25)")
def check_wrist_flip(wrist_flip_student, raise_on_fail: bool | None = None):
    """Check ``wrist_flip_student(q) -> (6,)`` against eq. (25), angles compared modulo 2 pi."""
    qs = SEED_ARM.random_joints(N_CASES, seed=SEED)
    cases = [Case((q,), f"q = {np.round(q, 3).tolist()}") for q in qs]
    mistakes = [
        Mistake(
            "theta5 must change sign: the flip of eq. (25) is theta5' = -theta5",
            predict=_flip_with(1, 1, 1),
        ),
        Mistake(
            "theta6 also turns by pi: eq. (25) is (theta4 + pi, -theta5, theta6 + pi)",
            predict=_flip_with(1, -1, 0),
        ),
        Mistake(
            "theta4 also turns by pi: eq. (25) is (theta4 + pi, -theta5, theta6 + pi)",
            predict=_flip_with(0, -1, 1),
        ),
        Mistake(
            "off by one: theta4, theta5, theta6 are q[3], q[4], q[5] (Python counts from 0); "
            "you changed q[2], q[3], q[4]",
            predict=lambda q: (
                np.asarray(q, float) + np.array([0, 0, math.pi, -2 * q[3], math.pi, 0])
            ),
        ),
        Mistake(
            "the joints are in radians: the 180 deg of eq. (25) is pi",
            predict=_flip_with(1, -1, 1, degrees=True),
        ),
        Mistake(
            "the flip only moves the wrist: theta1, theta2 and theta3 stay as they are",
            test=lambda g, e, q: (
                np.shape(g) == (6,) and close_angles(ANGLE_TOL)(np.asarray(g, float)[3:], e[3:])
            ),
        ),
    ]
    return run_check(
        "03.wrist_flip",
        wrist_flip_student,
        cases,
        wrist_flip_reference,
        mistakes,
        compare=close_angles(ANGLE_TOL),
        raise_on_fail=raise_on_fail,
        returns="array",
    )
