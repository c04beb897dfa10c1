r"""Forward kinematics of any serial arm as a sympy matrix: eq. (3)'s product for every table.

The paper builds :math:`{}^0T_6` as the product of one link transform per row of its DH table
(eq. 3, each of the form of eq. 2). :func:`fk_symbolic` does the same for any arm: a
:class:`labkit.kinematics.SerialArm` (standard or modified DH, revolute or prismatic joints, base
and tool poses), the paper's :class:`labkit.kinematics.Arm` or a bare
:class:`labkit.kinematics.DHTable`, in the joint symbols :math:`q_1 \dots q_n`
(:func:`joint_symbols`):

.. math::

    {}^BT_n(q) = T_{B0}\, \prod_{i=1}^{n} {}^{i-1}T_i(q_i) \quad (\text{then } T_{nT}
    \text{ with the tool}),

    {}^{i-1}T_i = R_x(\alpha_{i-1}) D_x(a_{i-1}) R_z(\theta_i) D_z(d_i) \ \text{(modified, eq. 2)},
    \qquad
    {}^{i-1}T_i = R_z(\theta_i) D_z(d_i) D_x(a_i) R_x(\alpha_i) \ \text{(standard)},

with :math:`\theta_i = q_i + \text{offset}_i` for a revolute joint and
:math:`d_i \to d_i + q_i` for a prismatic one. The table's numbers enter as exact multiples of
:math:`\pi/12` where they are one (so :math:`\cos(q + \pi/2)` becomes :math:`-\sin q`) and as
floats otherwise; ``symbols=("a", "alpha", "d")`` keeps those columns as symbols instead
(:func:`parameter_symbols` maps them to the table's values).

References
----------
J. J. Craig, *Introduction to Robotics*, 3rd ed., sec. 3.4-3.6 (modified DH); M. W. Spong et al.,
*Robot Modeling and Control*, sec. 3.2 (standard DH).

Examples
--------
>>> import sympy as sp
>>> from labkit.kinematics import DHTable
>>> planar = DHTable(a=[0.0, 0.5], alpha=[0.0, 0.0], d=[0.0, 0.0], offset=[0.0, 0.0])
>>> T = fk_symbolic(planar)
>>> sp.trigsimp(T[0, 3])
0.5*cos(q1)
>>> q1, q2 = joint_symbols(planar)
>>> sp.trigsimp(fk_symbolic(planar, symbols=("a",))[1, 3])
a1*sin(q1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np
import sympy as sp

from labkit._validate import as_flag
from labkit.errors import ConfigurationError

__all__ = [
    "fk_symbolic",
    "link_matrices_symbolic",
    "joint_symbols",
    "parameter_symbols",
    "SYMBOLIC_COLUMNS",
]

#: The DH columns :func:`fk_symbolic` can keep as symbols.
SYMBOLIC_COLUMNS = ("a", "alpha", "d", "offset")
#: Numbers this close to a multiple of pi/12 (rad), or to an integer, are taken as exact.
EXACT_TOL = 1e-12
#: Angles are recognised as exact multiples of this.
_ANGLE_STEP = math.pi / 12
_WHAT = (
    "an arm: a labkit.kinematics.SerialArm (e.g. models.get('puma560')), an Arm (e.g. SEED_ARM) "
    "or a DHTable"
)


@dataclass(frozen=True)
class _Row:
    """One joint's DH numbers, read from whichever arm type: ``theta`` is the constant angle of a
    prismatic joint."""

    a: float
    alpha: float
    d: float
    offset: float
    joint: str
    theta: float = 0.0


@dataclass(frozen=True)
class _Chain:
    convention: str
    rows: tuple
    T_base: np.ndarray
    T_tool: np.ndarray

    @property
    def n(self) -> int:
        return len(self.rows)


def _chain(arm, who: str) -> _Chain:
    """Any supported arm as a convention, rows, base and tool; a typed error otherwise."""
    from labkit.kinematics import DHTable
    from labkit.kinematics.arm import Arm
    from labkit.kinematics.dh import link_transform_modified

    try:
        from labkit.kinematics import SerialArm
    except ImportError:  # pragma: no cover - before labkit.kinematics has SerialArm
        SerialArm = ()
    if isinstance(arm, (bool, str, int, float, type(None))) or not isinstance(
        arm, (Arm, DHTable) + ((SerialArm,) if SerialArm else ())
    ):
        raise ConfigurationError(f"{who} takes {_WHAT} first, got {type(arm).__name__} {arm!r:.60}")
    if isinstance(arm, Arm):
        arm = arm.dh
    if isinstance(arm, DHTable):
        rows = tuple(
            _Row(float(a), float(al), float(d), float(o), "R")
            for a, al, d, o in arm.rows()[: arm.n_joints]
        )
        return _Chain("modified", rows, np.eye(4), link_transform_modified(*arm.tool))
    rows = tuple(
        _Row(
            float(r.a),
            float(r.alpha),
            float(r.d),
            float(r.offset),
            str(r.joint),
            float(getattr(r, "theta", 0.0) or 0.0),
        )
        for r in arm.rows
    )
    return _Chain(str(arm.convention), rows, np.asarray(arm.base), np.asarray(arm.tool))


def joint_symbols(arm) -> tuple:
    """The joint symbols ``q1 .. qn`` (real) of ``arm``, in joint order.

    >>> from labkit.kinematics import SEED_ARM
    >>> joint_symbols(SEED_ARM)
    (q1, q2, q3, q4, q5, q6)
    """
    n = _chain(arm, "joint_symbols").n
    return tuple(sp.symbols(f"q1:{n + 1}", real=True))


def _index(chain: _Chain, i: int) -> tuple[int, int]:
    """The subscripts of row ``i`` (0-based): ``(i, i + 1)`` for a_{i-1}, d_i (modified), else
    ``(i + 1, i + 1)``."""
    return (i, i + 1) if chain.convention == "modified" else (i + 1, i + 1)


def parameter_symbols(arm, symbols: Iterable[str] = SYMBOLIC_COLUMNS) -> dict:
    """The symbols :func:`fk_symbolic` uses for the ``symbols`` columns, mapped to the table's
    values (substitute them to get numbers back).

    Entries that are zero in the table stay 0 in the matrices and have no symbol. Subscripts
    follow the convention: modified row ``i`` holds :math:`a_{i-1}, \\alpha_{i-1}, d_i`, standard
    row ``i`` holds :math:`a_i, \\alpha_i, d_i`.

    >>> from labkit.kinematics import SEED_ARM
    >>> sorted(map(str, parameter_symbols(SEED_ARM, ("a", "d"))))
    ['a1', 'a2', 'a3', 'd4']
    """
    chain = _chain(arm, "parameter_symbols")
    cols = _columns(symbols)
    out = {}
    for i, row in enumerate(chain.rows):
        for col in cols:
            sym = _symbol(chain, i, col)
            if sym is not None:
                out[sym] = getattr(row, col)
    return out


def _columns(symbols) -> tuple:
    if isinstance(symbols, str):
        symbols = (symbols,)
    try:
        cols = tuple(symbols)
    except TypeError:
        cols = None
    if cols is None or any(c not in SYMBOLIC_COLUMNS for c in cols):
        raise ConfigurationError(
            f"symbols must name DH columns among {', '.join(SYMBOLIC_COLUMNS)}, got {symbols!r}"
        )
    return cols


def _symbol(chain: _Chain, i: int, col: str):
    """The symbol of column ``col`` of row ``i``, or None where the table holds 0."""
    if abs(getattr(chain.rows[i], col)) <= EXACT_TOL:
        return None
    ia, idd = _index(chain, i)
    k = idd if col in ("d", "offset") else ia
    return sp.Symbol(f"{col}{k}", real=True)


def _exact(x: float, angle: bool):
    """``x`` as an exact sympy number when it is (a multiple of pi/12, an integer), else a Float."""
    if angle:
        k = round(x / _ANGLE_STEP)
        if abs(x - k * _ANGLE_STEP) <= EXACT_TOL:
            return sp.pi * sp.Rational(k, 12)
    k = round(x)
    if abs(x - k) <= EXACT_TOL:
        return sp.Integer(k)
    return sp.Float(x)


def _pose(T: np.ndarray) -> sp.Matrix:
    """A numeric pose as a sympy matrix, rounding residue such as 6e-17 snapped to exact 0, 1."""
    return sp.Matrix(4, 4, [_exact(float(v), angle=False) for v in np.asarray(T).ravel()])


def _s_rot(axis: int, t) -> sp.Matrix:
    c, s = sp.cos(t), sp.sin(t)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    T = sp.eye(4)
    T[i, i], T[j, j], T[i, j], T[j, i] = c, c, -s, s
    return T


def _s_trans(x=0, y=0, z=0) -> sp.Matrix:
    T = sp.eye(4)
    T[0, 3], T[1, 3], T[2, 3] = x, y, z
    return T


def _link(chain: _Chain, i: int, q, cols: tuple) -> sp.Matrix:
    """Link transform of row ``i`` at joint symbol ``q``."""
    row = chain.rows[i]
    val = {}
    for col in ("a", "alpha", "d", "offset"):
        sym = _symbol(chain, i, col) if col in cols else None
        val[col] = sym if sym is not None else _exact(getattr(row, col), col in ("alpha", "offset"))
    if row.joint == "P":
        theta = _exact(row.theta, angle=True)
        d = val["d"] + q + val["offset"]
    else:
        theta = q + val["offset"]
        d = val["d"]
    a, alpha = val["a"], val["alpha"]
    if chain.convention == "modified":
        return _s_rot(0, alpha) * _s_trans(x=a) * _s_rot(2, theta) * _s_trans(z=d)
    return _s_rot(2, theta) * _s_trans(z=d) * _s_trans(x=a) * _s_rot(0, alpha)


def link_matrices_symbolic(arm, *, symbols: Iterable[str] = ()) -> list:
    r"""The link transforms :math:`{}^{i-1}T_i(q_i)` of eq. (3), one sympy matrix per joint.

    Parameters
    ----------
    arm : SerialArm, Arm or DHTable
    symbols : iterable of str
        DH columns to keep as symbols (see :func:`fk_symbolic`).

    Returns
    -------
    list of sympy.Matrix, length n

    Examples
    --------
    >>> from labkit.kinematics import SEED_ARM
    >>> link_matrices_symbolic(SEED_ARM)[4]
    Matrix([
    [-cos(q5), sin(q5),  0, 0],
    [       0,       0, -1, 0],
    [-sin(q5), -cos(q5), 0, 0],
    [       0,       0,  0, 1]])
    """
    chain = _chain(arm, "link_matrices_symbolic")
    cols = _columns(symbols)
    q = sp.symbols(f"q1:{chain.n + 1}", real=True)
    return [_link(chain, i, q[i], cols) for i in range(chain.n)]


def fk_symbolic(arm, *, tool: bool = False, symbols: Iterable[str] = (), simplify: bool = False):
    r"""The pose of the flange (or the tool) in the base frame as a sympy 4 x 4 matrix of
    ``q1 .. qn``: the product of eq. (3) for any arm.

    Parameters
    ----------
    arm : SerialArm, Arm or DHTable
        The arm; anything else is a :class:`~labkit.errors.ConfigurationError` (never the seed
        arm in its place).
    tool : bool
        Include the tool transform (``arm.fk_tool``; the tool row :math:`{}^6T_7` of eq. 7 for
        the paper's arm).
    symbols : iterable of str
        DH columns among ``"a"``, ``"alpha"``, ``"d"``, ``"offset"`` kept as symbols (``a1``,
        ``alpha1``, ``d2`` ...; :func:`parameter_symbols` gives their values); the others, the
        base and the tool enter as numbers.
    simplify : bool
        ``sympy.trigsimp`` each element (seconds for six joints; the default leaves the product
        as multiplied out).

    Returns
    -------
    sympy.Matrix, shape (4, 4)
        ``T_B6``-like: ``arm.fk(q)`` (or ``arm.fk_tool(q)``) as a formula.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM
    >>> T = fk_symbolic(SEED_ARM)
    >>> f = sp.lambdify(joint_symbols(SEED_ARM), T, "numpy")
    >>> q = [0.3, 0.6, 1.9, 0.4, -0.7, 1.1]
    >>> bool(np.allclose(np.array(f(*q), dtype=float), SEED_ARM.fk(q)))
    True
    >>> fk_symbolic(True)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: fk_symbolic takes an arm: a labkit.kinematics.SerialArm (e.g.
    models.get('puma560')), an Arm (e.g. SEED_ARM) or a DHTable first, got bool True
    """
    chain = _chain(arm, "fk_symbolic")
    tool = as_flag(tool, "tool")
    simplify = as_flag(simplify, "simplify")
    T = _pose(chain.T_base)
    for A in link_matrices_symbolic(arm, symbols=symbols):
        T = T * A
    if tool:
        T = T * _pose(chain.T_tool)
    if simplify:
        T = T.applyfunc(sp.trigsimp)
    return T
