"""Checks of notebook 08: the point interaction matrix, one IBVS velocity, the adaptive gain.

>>> import numpy as np
>>> def adaptive_gain(e, l0, linf, slope):    # forgot the "+ linf"
...     return (l0 - linf) * np.exp(-slope * e / (l0 - linf))
>>> check_adaptive_gain(adaptive_gain, raise_on_fail=False).hint.split(":")[0]
'you left out the floor lambda_inf'
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.servo import AdaptiveGain, interaction_matrix

__all__ = [
    "check_interaction_matrix",
    "check_ibvs_velocity",
    "check_adaptive_gain",
    "interaction_matrix_reference",
    "ibvs_velocity_reference",
    "adaptive_gain_reference",
]

N_CASES = 16
SEED = 8


# -- the interaction matrix ---------------------------------------------------------------------
def interaction_matrix_reference(x, y, Z):
    """C&H 2006 eq. (11): ``L_x`` (2, 6) of one normalised point (x, y) at depth Z."""
    return interaction_matrix([[x, y]], Z)


def _L_with(x, y, Z, *, trans_sign=1.0, use_Z=False, swap_rot=False, rot_sign=1.0):
    iz = Z if use_Z else 1.0 / Z
    T = trans_sign * np.array([[-iz, 0.0, x * iz], [0.0, -iz, y * iz]])
    if swap_rot:
        R = np.array([[x * y, -(1 + y * y), x], [1 + x * x, -x * y, -y]])
    else:
        R = np.array([[x * y, -(1 + x * x), y], [1 + y * y, -x * y, -x]])
    return np.hstack([T, rot_sign * R])


@exercise(
    "08.interaction_matrix",
    "interaction_matrix(x, y, Z): the 2x6 interaction matrix of one image point",
)
def check_interaction_matrix(interaction_matrix_student, raise_on_fail: bool | None = None):
    """Check ``interaction_matrix_student(x, y, Z) -> (2, 6)`` against C&H 2006 eq. (11)."""
    rng = np.random.default_rng(SEED)
    cases = []
    for _ in range(N_CASES):
        x, y = (float(v) for v in rng.uniform(-0.5, 0.5, 2))
        Z = float(rng.uniform(0.2, 1.5))
        cases.append(Case((x, y, Z), f"x = {x:.4f}, y = {y:.4f}, Z = {Z:.4f} m"))
    mistakes = [
        Mistake(
            "you returned the transpose: L has one row per image coordinate (x, y) and one column "
            "per twist component (vx, vy, vz, wx, wy, wz), shape (2, 6)",
            predict=lambda x, y, Z: interaction_matrix_reference(x, y, Z).T,
        ),
        Mistake(
            "the translational block has the wrong sign: when the camera moves right (+vx) a still "
            "point moves left in the image, so dx/dvx = -1/Z (row 1 starts -1/Z, 0, x/Z); "
            "(+1/Z, 0, -x/Z) is a moving point seen by a still camera",
            predict=lambda x, y, Z: _L_with(x, y, Z, trans_sign=-1.0),
        ),
        Mistake(
            "the translational entries scale with 1/Z, not Z: a far point moves less in the image "
            "(-1/Z, 0, x/Z)",
            predict=lambda x, y, Z: _L_with(x, y, Z, use_Z=True),
        ),
        Mistake(
            "x and y are swapped in the rotational block: row 1 (for x) is (x y, -(1 + x^2), y), "
            "row 2 (for y) is (1 + y^2, -x y, -x)",
            predict=lambda x, y, Z: _L_with(x, y, Z, swap_rot=True),
        ),
        Mistake(
            "x and y are swapped: row 1 is the x coordinate's (-1/Z, 0, x/Z, x y, -(1 + x^2), y), "
            "row 2 the y coordinate's",
            predict=lambda x, y, Z: interaction_matrix_reference(y, x, Z),
        ),
        Mistake(
            "the rotational block has the wrong sign: turning the camera about its y axis (+wy) "
            "moves the image to the left, dx/dwy = -(1 + x^2)",
            predict=lambda x, y, Z: _L_with(x, y, Z, rot_sign=-1.0),
        ),
    ]
    return run_check(
        "08.interaction_matrix",
        interaction_matrix_student,
        cases,
        interaction_matrix_reference,
        mistakes,
        compare=close(atol=1e-10, rtol=1e-10),
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("servo.interaction_matrix", interaction_matrix)],
    )


# -- one IBVS velocity ----------------------------------------------------------------------------
def ibvs_velocity_reference(s, s_star, L, lam):
    """C&H 2006 eq. (4): ``v_c = -lam L^+ (s - s*)`` with ``s`` (N, 2) stacked as
    (x0, y0, x1, y1, ...)."""
    e = (np.asarray(s, float) - np.asarray(s_star, float)).reshape(-1)
    return -lam * np.linalg.pinv(np.asarray(L, float)) @ e


def _ibvs_cases(seed: int):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(N_CASES):
        n = (4, 4, 5, 3)[i % 4]
        P = np.column_stack([rng.uniform(-0.08, 0.08, (n, 2)), rng.uniform(0.25, 0.6, n)])
        s = P[:, :2] / P[:, 2:]
        s_star = s + rng.normal(scale=0.05, size=s.shape)
        L = interaction_matrix(s, P[:, 2])
        lam = float(rng.choice([0.5, 1.0, 2.0, 4.0]))
        out.append(
            Case(
                (s, s_star, L, lam),
                f"{n} points, s =\n{np.round(s, 4)},\ns* =\n{np.round(s_star, 4)},\n"
                f"L of shape {L.shape}, lam = {lam}",
            )
        )
    return out


@exercise("08.ibvs_velocity", "ibvs_velocity(s, s_star, L, lam): the IBVS camera twist")
def check_ibvs_velocity(ibvs_velocity_student, raise_on_fail: bool | None = None):
    """Check ``ibvs_velocity_student(s, s_star, L, lam) -> (6,)`` against C&H 2006 eq. (4)."""
    mistakes = [
        Mistake(
            "your velocity has the opposite sign: v = -lam L^+ (s - s*); check both the minus in "
            "front of lam and the order of the error, e = s - s* (now minus goal)",
            predict=lambda s, ss, L, lam: -ibvs_velocity_reference(s, ss, L, lam),
        ),
        Mistake(
            "this is the transpose L^T e (a gradient step): IBVS uses the pseudo-inverse, "
            "np.linalg.pinv(L)",
            predict=lambda s, ss, L, lam: -lam * L.T @ (s - ss).reshape(-1),
        ),
        Mistake(
            "the error vector is stacked point by point, (x0, y0, x1, y1, ...), "
            "the order of L's rows: you stacked all x then all y "
            "(flatten the (N, 2) array row by row, .reshape(-1))",
            predict=lambda s, ss, L, lam: -lam * np.linalg.pinv(L) @ (s - ss).T.reshape(-1),
        ),
        Mistake(
            "you forgot the gain: v = -lam L^+ e",
            predict=lambda s, ss, L, lam: -np.linalg.pinv(L) @ (s - ss).reshape(-1),
        ),
    ]
    return run_check(
        "08.ibvs_velocity",
        ibvs_velocity_student,
        _ibvs_cases(SEED + 1),
        ibvs_velocity_reference,
        mistakes,
        compare=close(atol=1e-9, rtol=1e-8),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


# -- the adaptive gain ----------------------------------------------------------------------------
def adaptive_gain_reference(e, l0, linf, slope):
    """ViSP's adaptive gain, :class:`labkit.servo.AdaptiveGain`:
    ``(l0 - linf) exp(-slope e / (l0 - linf)) + linf``."""
    return float(AdaptiveGain(l0=l0, linf=linf, slope=slope)(e))


@exercise(
    "08.adaptive_gain", "adaptive_gain(e, l0, linf, slope): a gain high near the goal, low far away"
)
def check_adaptive_gain(adaptive_gain_student, raise_on_fail: bool | None = None):
    """Check ``adaptive_gain_student(e, l0, linf, slope) -> float`` against
    :class:`labkit.servo.AdaptiveGain`."""
    rng = np.random.default_rng(SEED + 2)
    cases = []
    for i in range(N_CASES):
        l0 = float(rng.uniform(2.0, 10.0))
        linf = float(l0 * rng.uniform(0.1, 0.8))
        slope = float(rng.uniform(0.05, 2.0))
        e = 0.0 if i % 5 == 0 else float(10 ** rng.uniform(-0.5, 2.7))
        cases.append(
            Case(
                (e, l0, linf, slope),
                f"e = {e:.4g} px, l0 = {l0:.4g}, linf = {linf:.4g}, slope = {slope:.4g}",
            )
        )
    mistakes = [
        Mistake(
            "you left out the floor lambda_inf: add + linf, "
            "so that the gain tends to linf far away (and is l0 at e = 0)",
            predict=lambda e, l0, li, k: (l0 - li) * np.exp(-k * e / (l0 - li)),
        ),
        Mistake(
            "the exponent is -slope e / (l0 - linf): "
            "without the division the gain's slope at e = 0 is not slope",
            predict=lambda e, l0, li, k: (l0 - li) * np.exp(-k * e) + li,
        ),
        Mistake(
            "the factor in front of the exponential is (l0 - linf), not l0: "
            "at e = 0 the gain must be l0",
            predict=lambda e, l0, li, k: l0 * np.exp(-k * e / (l0 - li)) + li,
        ),
        Mistake(
            "l0 and linf are swapped: the gain is l0 at e = 0 and tends to linf far away",
            predict=lambda e, l0, li, k: (li - l0) * np.exp(-k * e / (li - l0)) + l0,
        ),
        Mistake(
            "operator precedence: `-slope * e / l0 - linf` subtracts linf from the exponent; "
            "write -slope * e / (l0 - linf)",
            predict=lambda e, l0, li, k: (l0 - li) * np.exp(-k * e / l0 - li) + li,
        ),
        Mistake(
            "the exponent must be negative, exp(-slope e / (l0 - linf)): "
            "the gain falls as the error grows",
            predict=lambda e, l0, li, k: (l0 - li) * np.exp(k * e / (l0 - li)) + li,
        ),
    ]
    return run_check(
        "08.adaptive_gain",
        adaptive_gain_student,
        cases,
        adaptive_gain_reference,
        mistakes,
        compare=close(atol=1e-10, rtol=1e-10),
        raise_on_fail=raise_on_fail,
        forbidden=[("servo.AdaptiveGain", AdaptiveGain)],
    )
