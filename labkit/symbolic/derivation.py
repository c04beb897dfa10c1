r"""The kinematics of the paper, eqs. (4)-(26), derived step by step with sympy.

Each step is a :class:`Step` carrying the paper's equation number, a short name and a sympy
object (a matrix, an equation or an expression), so a student can follow the derivation in a
notebook (``step.latex()``) and :mod:`labkit.symbolic.check` can hold the printed paper to it.

The products are built the way one would by hand: :math:`{}^1T_3 = {}^1T_2\,{}^2T_3` collapses to
the sum angle :math:`\theta_2 + \theta_3` (eq. 4's :math:`c_{23}, s_{23}`), the wrist
:math:`{}^3T_6 = {}^3T_4\,{}^4T_5\,{}^5T_6` is multiplied separately, and
:math:`{}^0T_6 = {}^0T_3\,{}^3T_6` (eqs. 5-6). The inverse kinematics then premultiplies the
pose by the inverses the paper uses (eqs. 10, 14, 16, 21, 22) and equates the elements it
equates.

Examples
--------
>>> from labkit.kinematics import SEED_ARM
>>> from labkit.symbolic.derivation import derivation
>>> st = derivation(SEED_ARM)["6:px"]
>>> st.expr
c1*(c2*d2 + c23*d3 + d1 + d4*s23)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from labkit._validate import as_flag
from labkit.symbolic import dh
from labkit.symbolic.dh import c, c23, d, px, py, pz, s, s23, theta

__all__ = [
    "Step",
    "derivation",
    "simplify_shorthand",
    "rigid_inverse",
    "fk_expressions",
    "ik_expressions",
    "FK_KEYS",
]

d1, d2, d3, d4, d5 = d
c1, c2, c3, c4, c5, c6 = c[1:]
s1, s2, s3, s4, s5, s6 = s[1:]
a_, b_, k_, pm_ = (dh.SYMBOLS[n] for n in ("a", "b", "k", "pm"))


@dataclass(frozen=True)
class Step:
    """One step of the derivation: ``eq`` is the paper's equation number ("6"), ``name`` what it
    is."""

    eq: str
    name: str
    expr: object
    note: str = ""

    def latex(self) -> str:
        """The step as LaTeX (sympy's printer), for notebooks."""
        return sp.latex(self.expr)

    def _repr_latex_(self) -> str:  # Jupyter
        return f"$\\text{{eq. ({self.eq}) {self.name}: }}{self.latex()}$"


def _to_trig(e):
    rep = {c23: sp.cos(theta[1] + theta[2]), s23: sp.sin(theta[1] + theta[2])}
    for i in range(1, 7):
        rep[c[i]] = sp.cos(theta[i - 1])
        rep[s[i]] = sp.sin(theta[i - 1])
    return sp.sympify(e).xreplace(rep)


def _needs_trigsimp(e) -> bool:
    """True if ``e`` (expanded, shorthand) has a pattern trigsimp can shorten: a square
    :math:`c_i^2, s_i^2` or a product of joint 2 and 3 terms (a sum angle)."""
    for term in sp.Add.make_args(e):
        powers = term.as_powers_dict()
        if any(powers.get(c[i], 0) >= 2 or powers.get(s[i], 0) >= 2 for i in range(1, 7)):
            return True
        if (c[2] in powers or s[2] in powers) and (c[3] in powers or s[3] in powers):
            return True
        if (c23 in powers or s23 in powers) and (
            c[2] in powers or s[2] in powers or c23 in powers and s23 in powers
        ):
            return True
    return False


def simplify_shorthand(e):
    """Simplify an expression in the shorthand :math:`c_i, s_i, c_{23}, s_{23}` with ``trigsimp``
    (which applies :math:`c^2 + s^2 = 1` and the sum-angle identities of eq. 4), back in shorthand.

    Expressions with nothing to shorten are only expanded (trigsimp is slow).

    >>> simplify_shorthand(c1**2 * d1 + s1**2 * d1)
    d1
    """
    if isinstance(e, sp.MatrixBase):
        return e.applyfunc(simplify_shorthand)
    ex = sp.expand(e)
    if not _needs_trigsimp(ex):
        return ex
    return dh.shorthand(sp.trigsimp(sp.expand(_to_trig(ex))))


def _nest(e, groups):
    """Collect ``e`` by the first group of symbols, then each coefficient by the next groups."""
    e = sp.expand(e)
    if not groups:
        return e
    collected = sp.collect(e, groups[0], evaluate=False)
    out = 0
    for key, coeff in collected.items():
        out += key * _nest(coeff, groups[1:])
    return out


def rigid_inverse(T) -> sp.Matrix:
    r""":math:`T^{-1} = [R^T, -R^T p]` of a symbolic rigid transform, simplified in shorthand.

    The inverses of the inverse kinematics: :math:`({}^6T_7)^{-1}` of eq. (8),
    :math:`({}^0T_1)^{-1}` of eq. (10), :math:`({}^0T_3)^{-1}` of eq. (14),
    :math:`({}^3T_4)^{-1}` of eq. (16), and their product :math:`({}^0T_4)^{-1}` of eq. (22).
    """
    R, p = T[:3, :3], T[:3, 3]
    inv = sp.eye(4)
    inv[:3, :3] = R.T
    inv[:3, 3] = -R.T * p
    return simplify_shorthand(inv)


def derivation(arm) -> dict:
    r"""Every step of eqs. (1)-(26) for an arm of the paper's family, keyed ``"<eq>:<name>"``, in
    the paper's order.

    Parameters
    ----------
    arm : labkit.kinematics.Arm
        ``SEED_ARM`` or another arm of eq. (3)'s structure; the lengths stay the symbols
        :math:`d_1 \dots d_5`, so every such arm has the same derivation.

    Takes about a second the first time; the result is cached.

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``arm`` is not of the paper's family (for any arm's FK: ``fk_symbolic(arm)``).
    """
    dh.require_paper_arm(arm, "derivation", "fk_symbolic(arm) for its forward kinematics")
    return _derivation()


@lru_cache(maxsize=None)
def _derivation() -> dict:
    L = dh._link_matrices()
    st: dict[str, Step] = {}

    def add(eq, name, expr, note=""):
        st[f"{eq}:{name}"] = Step(eq, name, expr, note)

    th = sp.Symbol("theta", real=True)
    add("1", "T(x,theta)", dh.rot_x(th), "Rodrigues' formula about x")
    add("1", "T(y,theta)", dh.rot_y(th), "Rodrigues' formula about y")
    add("1", "T(z,theta)", dh.rot_z(th), "Rodrigues' formula about z")
    ai, al, di, ti = sp.symbols("a_{i-1} alpha_{i-1} d_i theta_i", real=True)
    add(
        "2",
        "T(i-1,i)",
        dh.link_transform_modified(ai, al, di, ti),
        "R_x(alpha) D_x(a) R_z(theta) D_z(d)",
    )
    for name, M in L.items():
        add("3", name, M, "eq. (2) applied to one row of the DH table")
    add("4", "c23", sp.Eq(c23, dh.shorthand(sp.expand_trig(sp.cos(theta[1] + theta[2])))))
    add("4", "s23", sp.Eq(s23, dh.shorthand(sp.expand_trig(sp.sin(theta[1] + theta[2])))))

    # forward kinematics, eqs. (5)-(7)
    T13 = simplify_shorthand(L["T12"] * L["T23"])
    T03 = sp.Matrix(simplify_shorthand(L["T01"] * T13))
    T03[0, 3], T03[1, 3] = sp.factor_terms(T03[0, 3]), sp.factor_terms(T03[1, 3])
    T36 = simplify_shorthand(L["T34"] * L["T45"] * L["T56"])
    T46 = simplify_shorthand(L["T45"] * L["T56"])
    add("5", "T13", T13, "the sum angle theta2 + theta3 appears (eq. 4)")
    add("5", "T03", T03)
    add("5", "T36", T36, "the wrist, frames 4, 5, 6 share one origin")
    T06 = sp.Matrix((T03 * T36).applyfunc(lambda e: _nest(e, [[c1, s1], [c23, s23]])))
    T06[0, 3] = sp.factor_terms(simplify_shorthand(T06[0, 3]))
    T06[1, 3] = sp.factor_terms(simplify_shorthand(T06[1, 3]))
    T06[2, 3] = simplify_shorthand(T06[2, 3])
    add("5", "T06", T06)
    names = [["r11", "r12", "r13", "px"], ["r21", "r22", "r23", "py"], ["r31", "r32", "r33", "pz"]]
    for i in range(3):
        for j in range(4):
            add("6", names[i][j], T06[i, j])
    P = dh.pose_matrix()
    T67 = L["T67"]
    add("7", "T07", P * T67, "eq. (5) times the tool matrix 6T7")

    # inverse kinematics
    T76 = rigid_inverse(T67)
    add("8", "(6T7)^-1", T76)
    add("8", "T06", dh.tool_pose_matrix() * T76)
    add("9", "T06", T06, "the same product as eq. (5)")
    inv01 = rigid_inverse(L["T01"])
    add("10", "(0T1)^-1", inv01)
    lhs10 = inv01 * P
    T16 = simplify_shorthand(T13 * T36)
    add("10", "1T6", T16)
    # eq. (11): element (2,4) of eq. (10)
    add("11", "element (2,4)", sp.Eq(lhs10[1, 3], T16[1, 3]))
    phi1 = sp.atan2(py, px)
    add(
        "11",
        "theta1",
        (phi1, phi1 - sp.pi),
        "two solutions: the arm faces the wrist or reaches over its back",
    )
    # eq. (12): elements (1,4), (3,4) of eq. (10)
    add("12", "element (1,4)", sp.Eq(T16[0, 3], lhs10[0, 3]))
    add("12", "element (3,4)", sp.Eq(T16[2, 3], lhs10[2, 3]))
    A = lhs10[0, 3] - d1
    lhs13 = sp.expand((T16[0, 3] - d1) ** 2 + T16[2, 3] ** 2 - d2**2 - d3**2 - d4**2) / 2
    add(
        "13",
        "sum of squares",
        sp.Eq(simplify_shorthand(lhs13), (A**2 + pz**2 - d2**2 - d3**2 - d4**2) / 2),
    )
    rho3 = d2 * sp.sqrt(d3**2 + d4**2)
    k_expr = (A**2 + pz**2 - d2**2 - d3**2 - d4**2) / (2 * rho3)
    add("13", "k", sp.Eq(k_, k_expr))
    th3 = sp.atan2(k_, pm_ * sp.sqrt(1 - k_**2)) - sp.atan2(d3, d4, evaluate=False)
    add("13", "theta3", th3, "pm = +1 or -1: elbow up or down")
    # eq. (14)
    inv03 = rigid_inverse(T03)
    add("14", "(0T3)^-1", inv03)
    lhs14 = inv03 * P
    add("15", "element (1,4)", sp.Eq(sp.collect(sp.expand(lhs14[0, 3]), [c23, s23]), T36[0, 3]))
    add("15", "element (2,4)", sp.Eq(sp.collect(sp.expand(lhs14[1, 3]), [c23, s23]), T36[1, 3]))
    # solve a c23 + b s23 = d3 + d2 c3, -a s23 + b c23 = -d4 - d2 s3
    x, y = sp.symbols("x y")
    sol = sp.solve(
        [a_ * x + b_ * y - (d3 + d2 * c3), -a_ * y + b_ * x + d4 + d2 * s3], [x, y], dict=True
    )[0]
    add("15", "c23", sp.Eq(c23, sp.factor_terms(sol[x])))
    add("15", "s23", sp.Eq(s23, sp.factor_terms(sol[y])))
    add("15", "theta2", sp.atan2(s23, c23) - theta[2], "four values: 2 for theta1 x 2 for theta3")
    # the four values: theta1 = phi makes c1 px + s1 py = +sqrt(px^2 + py^2), theta1 = phi - pi
    # makes it -sqrt
    four = []
    for front in (1, -1):
        a_val = front * sp.sqrt(px**2 + py**2) - d1
        k_val = (a_val**2 + pz**2 - d2**2 - d3**2 - d4**2) / (2 * rho3)
        for sign in (1, -1):
            t3 = sp.atan2(k_val, sign * sp.sqrt(1 - k_val**2)) - sp.atan2(d3, d4, evaluate=False)
            sub = {a_: a_val, b_: pz, c3: sp.cos(t3), s3: sp.sin(t3)}
            four.append(sp.atan2(sol[y].xreplace(sub), sol[x].xreplace(sub)) - t3)
    add(
        "15",
        "theta2 (four values)",
        tuple(four),
        "(theta1 front/back) x (elbow +/-): a = +-sqrt(px^2 + py^2) - d1, then eqs. (13) and (15)",
    )
    # eqs. (16)-(20)
    add("16", "3T6", T36)
    inv34 = rigid_inverse(L["T34"])
    add("16", "(3T4)^-1", inv34)
    add("17", "element (1,3)", sp.Eq(lhs14[0, 2], T36[0, 2]))
    add("17", "element (3,3)", sp.Eq(lhs14[2, 2], T36[2, 2]))
    add(
        "18",
        "theta4",
        sp.atan2(lhs14[2, 2], lhs14[0, 2]),
        "assumes sin(theta5) > 0; eq. (25) flips it",
    )
    add("19", "element (2,1)", sp.Eq(lhs14[1, 0], T36[1, 0]))
    add("19", "element (2,2)", sp.Eq(lhs14[1, 1], T36[1, 1]))
    add("20", "theta6", sp.atan2(-lhs14[1, 1], lhs14[1, 0]), "divides by sin(theta5), assumed > 0")
    # eqs. (21)-(24)
    add("21", "4T6", T46)
    inv04 = simplify_shorthand(inv34 * inv03)
    inv04 = inv04.applyfunc(lambda e: sp.collect(sp.expand(e), [c4, s4]) if e.has(d1) else e)
    add("22", "(0T4)^-1", inv04)
    lhs22 = inv04 * P
    add("23", "s5", sp.Eq(sp.expand(-lhs22[0, 2]), s5))
    add("23", "c5", sp.Eq(lhs22[2, 2], c5))
    add("24", "theta5", sp.atan2(-lhs22[0, 2], lhs22[2, 2]))
    add(
        "21",
        "theta6 (row 2)",
        sp.atan2(-lhs22[1, 0], -lhs22[1, 1]),
        "the kit's choice: -s6, -c6 of eq. (21) row 2, right even where sin(theta5) = 0",
    )
    # eq. (25): the wrist flip leaves 3T6 unchanged
    flip = {c4: -c4, s4: -s4, s5: -s5, c6: -c6, s6: -s6}
    add(
        "25",
        "3T6 flipped",
        T36.xreplace(flip),
        "theta4 + pi, -theta5, theta6 + pi: equal to 3T6, so the pose is unchanged",
    )
    return st


#: The pose elements of eq. (5), in the order :func:`fk_expressions` lists them.
FK_KEYS = ("r11", "r12", "r13", "px", "r21", "r22", "r23", "py", "r31", "r32", "r33", "pz")


def fk_expressions(arm, *, as_latex: bool = False) -> dict:
    r"""The flange pose of ``arm`` element by element: ``{"r11": expr, ..., "pz": expr}``.

    For the paper's family (``SEED_ARM``) the derived eq. (6) in its shorthand
    (:math:`c_i, s_i, c_{23}, s_{23}` and the lengths :math:`d_1 \dots d_4`); for any other
    :class:`~labkit.kinematics.SerialArm` the elements of :func:`labkit.symbolic.fk_symbolic`
    (its own numbers, joints ``q1 .. qn``, base included).

    Parameters
    ----------
    arm : SerialArm
        Anything else is a :class:`~labkit.errors.ConfigurationError`.
    as_latex : bool
        Return LaTeX strings instead of sympy expressions.

    Examples
    --------
    >>> from labkit.kinematics import SEED_ARM
    >>> fk_expressions(SEED_ARM)["pz"]
    -c23*d4 + d2*s2 + d3*s23
    >>> fk_expressions(SEED_ARM, as_latex=True)["r33"]
    '- c_{23} c_{5} + c_{4} s_{23} s_{5}'
    >>> fk_expressions(True)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: fk_expressions takes an arm: a labkit.kinematics.SerialArm
    (e.g. models.get('puma560')), an Arm (e.g. SEED_ARM) or a DHTable first, got bool True
    """
    from labkit.kinematics.arm import Arm
    from labkit.symbolic.serial import _chain, fk_symbolic

    as_latex = as_flag(as_latex, "as_latex")
    if isinstance(arm, Arm):
        st = _derivation()
        out = {k: st[f"6:{k}"].expr for k in FK_KEYS}
    else:
        _chain(arm, "fk_expressions")  # the type check, naming this function
        T = fk_symbolic(arm)
        out = {k: T[i // 4, i % 4] for i, k in enumerate(FK_KEYS)}
    return {k: sp.latex(v) for k, v in out.items()} if as_latex else out


def ik_expressions(arm, *, as_latex: bool = False) -> dict:
    r"""The derived closed-form inverse kinematics, eq. (26), of an arm of the paper's family
    (:class:`labkit.kinematics.Arm`, e.g. ``SEED_ARM``), as sympy expressions.

    ``theta1`` is a pair (front, back); ``theta3`` contains ``pm`` (:math:`\pm 1`, the elbow)
    and ``k``; ``c23``, ``s23`` contain ``a``, ``b``; ``theta4``, ``theta5``, ``theta6`` are in the
    pose elements and the earlier joints. ``theta6`` is eq. (20); ``theta6_row2`` the kit's
    eq. (21) variant.

    >>> from labkit.kinematics import SEED_ARM
    >>> sorted(ik_expressions(SEED_ARM))
    ['a', 'b', 'c23', 'k', 's23', 'theta1', 'theta2', 'theta3', 'theta4', 'theta5', 'theta6',
     'theta6_row2']
    """
    dh.require_paper_arm(arm, "ik_expressions", "arm.ik_numeric(T) (numeric IK)")
    as_latex = as_flag(as_latex, "as_latex")
    st = _derivation()
    out = {
        "theta1": st["11:theta1"].expr,
        "a": c1 * px + s1 * py - d1,
        "b": pz,
        "k": st["13:k"].expr.rhs,
        "theta3": st["13:theta3"].expr,
        "c23": st["15:c23"].expr.rhs,
        "s23": st["15:s23"].expr.rhs,
        "theta2": st["15:theta2"].expr,
        "theta4": st["18:theta4"].expr,
        "theta5": st["24:theta5"].expr,
        "theta6": st["20:theta6"].expr,
        "theta6_row2": st["21:theta6 (row 2)"].expr,
    }
    if as_latex:
        return {
            k: (tuple(sp.latex(x) for x in v) if isinstance(v, tuple) else sp.latex(v))
            for k, v in out.items()
        }
    return out
