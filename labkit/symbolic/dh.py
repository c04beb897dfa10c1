r"""Symbols and the forward-kinematics building blocks, derived from the DH table (eqs. 1-3).

Nothing here is transcribed from the paper's results: the elementary rotations of eq. (1) come
from Rodrigues' formula, the link transform of eq. (2) is the product
:math:`R_x(\alpha_{i-1}) D_x(a_{i-1}) R_z(\theta_i) D_z(d_i)` (Craig's modified convention), and
the seven matrices of eq. (3) are eq. (2) applied to the rows of the DH table, the same table as
``labkit.kinematics.SEED_ARM.dh`` with the lengths left symbolic.

Joint symbols ``theta1 .. theta6`` are the joint values :math:`q_i`; the constant offsets of the
table (:math:`\pi` on joints 4 and 5) are added inside eq. (2), exactly as the paper's eq. (3)
does (its :math:`c_4` is :math:`\cos q_4`, and :math:`\cos(q_4 + \pi) = -c_4`).

Examples
--------
>>> from labkit.kinematics import SEED_ARM
>>> from labkit.symbolic import dh
>>> dh.link_matrices(SEED_ARM)["T34"]
Matrix([
[-c4, s4,  0,  d3],
[  0,  0, -1, -d4],
[-s4, -c4, 0,   0],
[  0,  0,  0,   1]])
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

__all__ = [
    "theta",
    "d",
    "c",
    "s",
    "c23",
    "s23",
    "theta23",
    "r",
    "px",
    "py",
    "pz",
    "pose_matrix",
    "tool_pose_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
    "trans",
    "link_transform_modified",
    "DH_ROWS",
    "TOOL_ROW",
    "link_matrices",
    "shorthand",
    "expand_shorthand",
    "SYMBOLS",
]

#: Joint values :math:`\theta_1 \dots \theta_6` (the joint coordinates q, radians).
theta = sp.symbols("theta1:7", real=True)
#: The paper's lengths :math:`d_1 \dots d_5`.
d = sp.symbols("d1:6", positive=True)
#: Shorthand :math:`c_i = \cos\theta_i`, :math:`s_i = \sin\theta_i` (eq. 2's text), 1-based tuples
#: padded at index 0 so that ``c[1]`` is :math:`c_1`.
c = (None,) + sp.symbols("c1:7", real=True)
s = (None,) + sp.symbols("s1:7", real=True)
#: :math:`c_{23} = \cos(\theta_2 + \theta_3)`, :math:`s_{23} = \sin(\theta_2 + \theta_3)` (eq. 4).
c23, s23 = sp.symbols("c23 s23", real=True)
theta23 = sp.Symbol("theta23", real=True)

#: The pose elements of eq. (5): ``r[i][j]`` is :math:`r_{ij}` (1-based), ``px, py, pz``.
r = [[None] * 4] + [
    [None] + [sp.Symbol(f"r{i}{j}", real=True) for j in (1, 2, 3)] for i in (1, 2, 3)
]
px, py, pz = sp.symbols("px py pz", real=True)


def pose_matrix() -> sp.Matrix:
    """The symbolic flange pose of eq. (5), :math:`[r_{ij}, p]`."""
    return sp.Matrix(
        [[r[i][1], r[i][2], r[i][3], pp] for i, pp in zip((1, 2, 3), (px, py, pz))] + [[0, 0, 0, 1]]
    )


def tool_pose_matrix() -> sp.Matrix:
    """The symbolic tool pose of eq. (8), :math:`[n, o, a, t]`."""
    rows = [[sp.Symbol(f"{v}{ax}", real=True) for v in "noat"] for ax in "xyz"]
    return sp.Matrix(rows + [[0, 0, 0, 1]])


def _skew(k):
    return sp.Matrix([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])


def _rodrigues(axis, angle) -> sp.Matrix:
    k = sp.Matrix(axis)
    R = sp.cos(angle) * sp.eye(3) + sp.sin(angle) * _skew(k) + (1 - sp.cos(angle)) * k * k.T
    T = sp.eye(4)
    T[:3, :3] = R
    return T


def rot_x(angle) -> sp.Matrix:
    r""":math:`T(x, \theta)` of eq. (1), from Rodrigues' formula about :math:`(1, 0, 0)`.

    >>> rot_x(sp.Symbol("t"))[1:3, 1:3]
    Matrix([
    [cos(t), -sin(t)],
    [sin(t),  cos(t)]])
    """
    return _rodrigues((1, 0, 0), angle)


def rot_y(angle) -> sp.Matrix:
    r""":math:`T(y, \theta)` of eq. (1), from Rodrigues' formula about :math:`(0, 1, 0)`."""
    return _rodrigues((0, 1, 0), angle)


def rot_z(angle) -> sp.Matrix:
    r""":math:`T(z, \theta)` of eq. (1), from Rodrigues' formula about :math:`(0, 0, 1)`."""
    return _rodrigues((0, 0, 1), angle)


def trans(x=0, y=0, z=0) -> sp.Matrix:
    """Homogeneous translation."""
    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def link_transform_modified(a, alpha, dd, th) -> sp.Matrix:
    r"""Eq. (2), derived:
    :math:`{}^{i-1}T_i = R_x(\alpha_{i-1}) D_x(a_{i-1}) R_z(\theta_i) D_z(d_i)`.

    >>> a, al, dd, th = sp.symbols("a alpha d theta")
    >>> link_transform_modified(a, al, dd, th)[1, :]
    Matrix([[sin(theta)*cos(alpha), cos(alpha)*cos(theta), -sin(alpha), -d*sin(alpha)]])
    """
    return sp.simplify(rot_x(alpha) * trans(x=a) * rot_z(th) * trans(z=dd))


#: The DH rows ``(a_{i-1}, alpha_{i-1}, d_i, offset_i)``, the table of ``SEED_ARM.dh`` with
#: symbolic lengths.
DH_ROWS = (
    (0, 0, 0, 0),
    (d[0], sp.pi / 2, 0, 0),
    (d[1], 0, 0, 0),
    (d[2], sp.pi / 2, d[3], sp.pi),
    (0, sp.pi / 2, 0, sp.pi),
    (0, sp.pi / 2, 0, 0),
)
#: The fixed tool row of eq. (3), :math:`{}^6T_7`: :math:`R_z(\pi/2)` then :math:`d_5` along z.
TOOL_ROW = (0, 0, d[4], sp.pi / 2)


def shorthand(expr):
    r"""Rewrite :math:`\cos\theta_i, \sin\theta_i` (and of :math:`\theta_2 + \theta_3`) as the
    paper's shorthand :math:`c_i, s_i, c_{23}, s_{23}`.

    >>> shorthand(sp.cos(theta[1] + theta[2]) * sp.sin(theta[0]))
    c23*s1
    """
    rep = {sp.cos(theta[1] + theta[2]): c23, sp.sin(theta[1] + theta[2]): s23}
    for i in range(6):
        rep[sp.cos(theta[i])] = c[i + 1]
        rep[sp.sin(theta[i])] = s[i + 1]
    return expr.xreplace(rep) if hasattr(expr, "xreplace") else expr


def expand_shorthand(expr):
    r"""Replace :math:`c_{23}, s_{23}` by eq. (4), :math:`c_2 c_3 - s_2 s_3` and
    :math:`c_2 s_3 + s_2 c_3`.

    >>> expand_shorthand(c23 + s23)
    c2*c3 + c2*s3 + c3*s2 - s2*s3
    """
    return sp.sympify(expr).xreplace(
        {c23: c[2] * c[3] - s[2] * s[3], s23: c[2] * s[3] + s[2] * c[3]}
    )


def link_matrices(arm) -> dict:
    r"""The seven matrices of eq. (3) in shorthand, keyed ``"T01" .. "T56", "T67"``, of an arm
    of the paper's family (:class:`labkit.kinematics.Arm`, e.g. ``SEED_ARM``; its lengths stay
    the symbols :math:`d_1 \dots d_5`).

    Each is :func:`link_transform_modified` of one DH row, with
    :math:`\theta_i = q_i + \text{offset}_i`. Any other arm's link matrices, in its own
    numbers: :func:`labkit.symbolic.link_matrices_symbolic`.

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``arm`` is not an arm of the paper's family.
    """
    require_paper_arm(arm, "link_matrices", "link_matrices_symbolic(arm)")
    return _link_matrices()


def require_paper_arm(arm, who: str, instead: str) -> None:
    """A :class:`~labkit.errors.ConfigurationError` unless ``arm`` is of the paper's family
    (eq. 3's table with lengths d1 .. d5), saying what to call ``instead``."""
    from labkit.errors import ConfigurationError
    from labkit.kinematics.arm import Arm

    if isinstance(arm, Arm):
        return
    try:
        from labkit.kinematics import SerialArm
    except ImportError:  # pragma: no cover - before labkit.kinematics has SerialArm
        SerialArm = ()
    if SerialArm and isinstance(arm, SerialArm):
        raise ConfigurationError(
            f"{who} derives the paper's arm (eqs. 1-26, lengths d1 .. d5); {arm.name} is not of "
            f"its family: use {instead}"
        )
    raise ConfigurationError(
        f"{who} takes the arm first (labkit.kinematics.SEED_ARM or another "
        f"labkit.kinematics.Arm), got {type(arm).__name__} {arm!r:.60}"
    )


@lru_cache(maxsize=None)
def _link_matrices() -> dict:
    out = {}
    for i, (a, al, dd, off) in enumerate(DH_ROWS):
        M = link_transform_modified(a, al, dd, theta[i] + off)
        out[f"T{i}{i + 1}"] = shorthand(sp.expand_trig(M).applyfunc(sp.expand))
    out["T67"] = link_transform_modified(*TOOL_ROW)
    return out


def _symbol_table() -> dict:
    tab = {f"theta{i + 1}": theta[i] for i in range(6)}
    tab.update({f"d{i + 1}": d[i] for i in range(5)})
    tab.update({f"c{i}": c[i] for i in range(1, 7)})
    tab.update({f"s{i}": s[i] for i in range(1, 7)})
    tab.update(c23=c23, s23=s23, theta23=theta23, px=px, py=py, pz=pz)
    tab.update({f"r{i}{j}": r[i][j] for i in (1, 2, 3) for j in (1, 2, 3)})
    for sym in tool_pose_matrix()[:3, :]:
        tab[str(sym)] = sym
    for name in ("rho", "phi", "k", "a", "b", "pm"):
        tab[name] = sp.Symbol(name, real=True)
    tab["theta"] = sp.Symbol("theta", real=True)
    for name, latex in (
        ("a_im1", "a_{i-1}"),
        ("alpha_im1", "alpha_{i-1}"),
        ("d_i", "d_i"),
        ("theta_i", "theta_i"),
    ):
        tab[name] = sp.Symbol(latex, real=True)
    tab["deg"] = sp.pi / 180
    for i in (4, 5, 6):
        tab[f"theta{i}_f"] = sp.Symbol(f"theta{i}_f", real=True)
    return tab


#: Every name a transcription may use, mapped to its sympy symbol.
SYMBOLS = _symbol_table()
