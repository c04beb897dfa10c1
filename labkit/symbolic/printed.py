r"""The paper's eqs. (1)-(26) as printed, transcribed into data, typos included.

One :class:`Printed` record per printed equation, matrix, matrix element or line, with its
equation number and its place on the page. The unnumbered lines printed between numbered
equations are attributed to the nearest equation number (the place says where they sit).
Nothing is corrected here: :mod:`labkit.symbolic.check` decides what holds.

Notation of the transcription (sympy syntax, so it parses):

* ``c1 .. c6``, ``s1 .. s6``, ``c23``, ``s23`` as in the paper; ``theta23`` is
  :math:`\theta_{23}`; ``r11 .. r33``, ``px, py, pz`` the pose of eq. (5); ``nx .. tz`` the tool
  pose of eq. (8).
* Matrices are nested lists ``[[..], [..], [..], [..]]``, rows top to bottom.
* ``pm`` is the paper's :math:`\pm` (it takes the values +1 and -1); ``A or B`` the paper's
  alternatives (eq. 26 writes "or"; eq. 11 stacks them in a brace).
* Implicit products (:math:`c_1 p_x`) are written ``c1*px``; the paper's order of factors and
  terms is kept. ``180*deg`` is the paper's :math:`180^\circ`.
* A ``chain`` record is a printed product of named matrices, written with the kit's names
  (``T03`` for :math:`{}^0T_3`, ``inv(T03)`` for its inverse, ``P`` for the printed
  :math:`[r_{ij}, p]` matrix, ``Q`` for :math:`[n, o, a, t]`); the factors that the paper prints
  out in full are separate ``matrix`` records, so a wrong element is reported once, where it is.

Examples
--------
>>> from labkit.symbolic.printed import PRINTED
>>> r12 = [p for p in PRINTED if p.eq == "6" and p.item == "r12"][0]
>>> r12.printed
'r12 = c1*(c23*(-c4*c5*s6 - s4*c6) + s23*s5*s6) - s1*(s4*c5*s6 - s1*c4*c6)'
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from labkit.errors import ConfigurationError

__all__ = ["Printed", "PRINTED", "by_key", "altered"]

#: The sum of squares that eqs. (13) and (26) divide by 2 or 2 rho.
_SQ = "((c1*px + s1*py - d1)**2 + pz**2 - d2**2 - d3**2 - d4**2)"
_INV03 = (
    "[[c1*c23, s1*c23, s23, -(d2*c3 + d1*c23)], [-c1*s23, -s1*s23, c23, (d2*s3 + d1*s23)], "
    "[s1, -c1, 0, 0], [0, 0, 0, 1]]"
)
_S5_POS = (("theta5", 0.05, 3.0916),)  # sin(theta5) > 0: (name, lo, hi)


@dataclass(frozen=True)
class Printed:
    r"""One printed item.

    Attributes
    ----------
    eq : str
        The equation number as printed ("6"), or the nearest one for an unnumbered line.
    item : str
        What it is: ``"r12"``, ``"(3T4)^-1"``, ``"theta4"``, ``"line 1"``.
    place : str
        Where it is printed, for a reader holding the paper.
    kind : str
        ``matrix`` (compared element by element with the derivation ``target``), ``equation``
        (holds on the arm: the pose symbols are the FK of random joints), ``angle`` (an equation
        between angles, modulo 2 pi), ``chain`` (a product of named matrices), ``flip``
        (eq. 25), ``definition``, ``prose`` or ``garbled``.
    printed : str
        The transcription, faithful to the page.
    target : str
        For ``matrix``: the key of the derivation step it must equal.
    where : tuple of (name, expression)
        The paper's own definitions in force for this item (eq. 13's :math:`\rho, \phi, k`...),
        in order; a name may override a symbol (eq. 24's ``s5`` is eq. 23's left side).
    domain : tuple of (name, lo, hi)
        Restrictions of the random joints, ``(("theta5", lo, hi),)``, for items the paper states
        under a condition (eqs. 18, 20 assume :math:`\sin\theta_5 > 0`).
    reading : tuple of str
        For ``garbled`` items: the intended lines, as the kit reads them (checked in turn).
    note : str
        What the reader should know (a caveat, a notation).
    custom : str
        For ``prose`` claims that can be checked: the name of the check in :mod:`check`.
    step : str
        The key of the derivation step this item corresponds to (shown next to an erratum).
    """

    eq: str
    item: str
    place: str
    kind: str
    printed: str
    target: str = ""
    where: tuple = ()
    domain: tuple = ()
    reading: tuple = ()
    note: str = ""
    custom: str = ""
    step: str = ""

    @property
    def key(self) -> str:
        return f"{self.eq}:{self.item}"


def _m(eq, item, place, printed, target, **kw):
    return Printed(eq, item, place, "matrix", printed, target=target, **kw)


def _e(eq, item, place, printed, **kw):
    return Printed(eq, item, place, "equation", printed, **kw)


def _a(eq, item, place, printed, **kw):
    return Printed(eq, item, place, "angle", printed, **kw)


_W13 = (("rho", "d2*sqrt(d3**2 + d4**2)"), ("phi", "atan2(d2*d3, d2*d4)"), ("k", f"{_SQ}/(2*rho)"))
_W15 = (("a", "c1*px + s1*py - d1"), ("b", "pz"))

PRINTED: tuple[Printed, ...] = (
    # ---- eq. (1): elementary rotations
    _m(
        "1",
        "T(x,theta)",
        "first matrix",
        "[[1, 0, 0, 0], [0, cos(theta), -sin(theta), 0], [0, sin(theta), cos(theta), 0], "
        "[0, 0, 0, 1]]",
        "1:T(x,theta)",
    ),
    _m(
        "1",
        "T(y,theta)",
        "second matrix",
        "[[cos(theta), 0, sin(theta), 0], [0, 1, 0, 0], [-sin(theta), 0, cos(theta), 0], "
        "[0, 0, 0, 1]]",
        "1:T(y,theta)",
    ),
    _m(
        "1",
        "T(z,theta)",
        "third matrix",
        "[[cos(theta), -sin(theta), 0, 0], [sin(theta), cos(theta), 0, 0], [0, 0, 1, 0], "
        "[0, 0, 0, 1]]",
        "1:T(z,theta)",
    ),
    # ---- eq. (2): the modified DH link transform
    _m(
        "2",
        "T(i-1,i)",
        "the link matrix",
        "[[cos(theta_i), -sin(theta_i), 0, a_im1], "
        "[sin(theta_i)*cos(alpha_im1), cos(theta_i)*cos(alpha_im1), "
        "-sin(alpha_im1), -sin(alpha_im1)*d_i], "
        "[sin(theta_i)*sin(alpha_im1), cos(theta_i)*sin(alpha_im1), "
        "cos(alpha_im1), cos(alpha_im1)*d_i], "
        "[0, 0, 0, 1]]",
        "2:T(i-1,i)",
    ),
    Printed(
        "3",
        "origins 4,5,6",
        "text between (2) and (3)",
        "prose",
        "{4, 5, 6} 坐标系原点重合 (the origins of frames 4, 5, 6 coincide)",
        custom="wrist_origins",
    ),
    # ---- eq. (3): the seven link matrices
    _m(
        "3",
        "0T1",
        "row 1, left",
        "[[c1, -s1, 0, 0], [s1, c1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]",
        "3:T01",
    ),
    _m(
        "3",
        "1T2",
        "row 1, right",
        "[[c2, -s2, 0, d1], [0, 0, -1, 0], [s2, c2, 0, 0], [0, 0, 0, 1]]",
        "3:T12",
    ),
    _m(
        "3",
        "2T3",
        "row 2, left",
        "[[c3, -s3, 0, d2], [s3, c3, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]",
        "3:T23",
    ),
    _m(
        "3",
        "3T4",
        "row 2, right",
        "[[-c4, s4, 0, d3], [0, 0, -1, -d4], [-s4, -c4, 0, 0], [0, 0, 0, 1]]",
        "3:T34",
    ),
    _m(
        "3",
        "4T5",
        "row 3, left",
        "[[-c5, s5, 0, 0], [0, 0, -1, 0], [-s5, -c5, 0, 0], [0, 0, 0, 1]]",
        "3:T45",
    ),
    _m(
        "3",
        "5T6",
        "row 3, right",
        "[[c6, -s6, 0, 0], [0, 0, -1, 0], [s6, c6, 0, 0], [0, 0, 0, 1]]",
        "3:T56",
    ),
    _m("3", "6T7", "row 4", "[[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, d5], [0, 0, 0, 1]]", "3:T67"),
    # ---- eq. (4)
    _e("4", "c23", "line 1", "c23 = c2*c3 - s2*s3", where=(("c23", "cos(theta2 + theta3)"),)),
    _e("4", "s23", "line 2", "s23 = c2*s3 + s2*c3", where=(("s23", "sin(theta2 + theta3)"),)),
    # ---- eq. (5)
    Printed(
        "5",
        "0T6",
        "the product and its elements",
        "definition",
        "T06 = T01*T12*T23*T34*T45*T56 = [[r11, r12, r13, px], [r21, r22, r23, py], "
        "[r31, r32, r33, pz], [0, 0, 0, 1]]",
        note=(
            "defines r_ij and p_i as the elements of the product; "
            "the paper abbreviates 0T1 1T2 ... 5T6 as 0T1 T2 ... T6"
        ),
    ),
    # ---- eq. (6): the flange pose, element by element
    _e(
        "6",
        "r11",
        "line 1-2",
        "r11 = c1*(c23*(c4*c5*c6 - s4*s6) - s23*s5*c6) + s1*(s4*c5*c6 + c4*s6)",
    ),
    _e(
        "6",
        "r12",
        "line 3-4",
        "r12 = c1*(c23*(-c4*c5*s6 - s4*c6) + s23*s5*s6) - s1*(s4*c5*s6 - s1*c4*c6)",
    ),
    _e("6", "r13", "line 5", "r13 = c1*(c23*c4*s5 + s23*c5) + s1*s4*s5"),
    _e("6", "px", "line 6", "px = c1*(c23*d3 + s23*d4 + c2*d2 + d1)"),
    _e(
        "6",
        "r21",
        "line 8-9",
        "r21 = s1*(c23*(c4*c5*c6 - s4*s6) - s23*s5*c6) - c1*(s4*c5*c6 + c4*s6)",
    ),
    _e(
        "6",
        "r22",
        "line 10-11",
        "r22 = s1*(c23*(-c4*c5*s6 - s4*c6) + s23*s5*s6) + c1*(s4*c5*s6 - c4*c6)",
    ),
    _e("6", "r23", "line 12", "r23 = s1*(c23*c4*s5 + s23*c5) - c1*s4*s5"),
    _e("6", "py", "line 13", "py = s1*(c23*d3 + s23*d4 + c2*d2 + d1)"),
    _e("6", "r31", "line 15", "r31 = s23*(c4*c5*c6 - s4*s6) + c23*s5*c6"),
    _e("6", "r32", "line 16", "r32 = -s23*(c4*c5*s6 + s4*c6) - c23*s5*s6"),
    _e("6", "r33", "line 17", "r33 = s23*c4*s5 - c23*c5"),
    _e("6", "pz", "line 18", "pz = s23*d3 - c23*d4 + s2*d2"),
    # ---- eq. (7): the tool
    _m(
        "7",
        "6T7",
        "second factor",
        "[[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, d5], [0, 0, 0, 1]]",
        "3:T67",
    ),
    _m(
        "7",
        "0T7",
        "the product, right of the last '='",
        "[[r12, -r11, r13, d5*r13 + px], [r22, -r21, r23, d5*r23 + py], "
        "[r32, -r31, r33, d5*r33 + pz], [0, 0, 0, 1]]",
        "7:T07",
    ),
    # ---- eq. (8)
    _m(
        "8",
        "(6T7)^-1",
        "second factor",
        "[[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 1, -d5], [0, 0, 0, 1]]",
        "8:(6T7)^-1",
    ),
    Printed(
        "8",
        "0T6 = 0T7 (6T7)^-1",
        "the whole line",
        "chain",
        "T06 = T07 * inv(T67) = Q * inv(T67)",
        note="Q is the printed [n o a t] matrix, the tool pose",
    ),
    # ---- eq. (9)
    Printed(
        "9",
        "0T6 = product",
        "the whole equation",
        "chain",
        "P = T01 * T12 * T23 * T34 * T45 * T56",
        note="the equation the inverse kinematics solves; it restates eq. (5)",
    ),
    # ---- eq. (10)
    _m(
        "10",
        "(0T1)^-1",
        "first factor",
        "[[c1, s1, 0, 0], [-s1, c1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]",
        "10:(0T1)^-1",
    ),
    Printed(
        "10",
        "1T6 = (0T1)^-1 0T6",
        "the whole line",
        "chain",
        "T16 = inv(T01) * T06 = inv(T01) * P",
        note="the text says 'transposing 0T1'; for this pure rotation the transpose is the inverse",
    ),
    # ---- eq. (11): theta1 (typographically garbled)
    _e(
        "11",
        "px = rho cos(phi)",
        "left brace, row 1",
        "px = rho*cos(phi)",
        where=(("rho", "sqrt(px**2 + py**2)"), ("phi", "atan2(py, px)")),
    ),
    _e(
        "11",
        "py = rho sin(phi)",
        "left brace, row 2",
        "py = rho*sin(phi)",
        where=(("rho", "sqrt(px**2 + py**2)"), ("phi", "atan2(py, px)")),
    ),
    Printed(
        "11",
        "phi = ...",
        "left brace, row 3",
        "garbled",
        "phi = atan2(py, px) - s1*px + c1*py =",
        reading=("phi = atan2(py, px)", "-s1*px + c1*py = 0"),
        where=(("phi", "atan2(py, px)"),),
        note=(
            "two equations run together: the definition of phi and element (2,4) of eq. (10), "
            "whose right-hand side 0 is lost"
        ),
    ),
    Printed(
        "11",
        "rho",
        "left brace, row 4",
        "definition",
        "rho = sqrt(px**2 + py**2)",
        note="defines rho",
    ),
    Printed(
        "11",
        "sin(phi - theta1)",
        "middle, after the first arrow",
        "garbled",
        "sin(phi - theta1) =",
        reading=("sin(phi - theta1) = 0",),
        where=(("phi", "atan2(py, px)"),),
        note="the equation has no right-hand side; the brace that follows lists its solutions",
    ),
    _a(
        "11",
        "theta1 (middle)",
        "middle brace",
        "theta1 = phi or theta1 = phi - pi",
        where=(("phi", "atan2(py, px)"),),
    ),
    _a(
        "11",
        "theta1 (right)",
        "right brace",
        "theta1 = phi = atan2(py, px) or theta1 = phi - pi = atan2(py, px) - pi",
        where=(("phi", "atan2(py, px)"),),
    ),
    # ---- eq. (12): elements (1,4), (3,4) of eq. (10)
    _e("12", "left, line 1", "left brace, row 1", "d3*c23 + d4*s23 + d2*c2 + d1 = c1*px + s1*py"),
    _e("12", "left, line 2", "left brace, row 2", "d3*s23 - d4*c23 + d2*s2 = pz"),
    _e("12", "right, line 1", "right brace, row 1", "d3*c23 + d4*s23 + d2*c2 = c1*px + s1*py - d1"),
    _e("12", "right, line 2", "right brace, row 2", "d3*s23 - d4*c23 + d2*s2 = pz"),
    # ---- eq. (13): theta3
    _e(
        "13",
        "sum of squares",
        "lines 1-2",
        f"d2*d3*cos(theta23 - theta2) + d2*d4*sin(theta23 - theta2) = {_SQ}/2",
        where=(("theta23", "theta2 + theta3"),),
    ),
    _e(
        "13",
        "d2 d3 = rho sin(phi)",
        "brace, row 1",
        "d2*d3 = rho*sin(phi)",
        where=_W13,
        note="rho and phi are new here: the paper reuses the names of eq. (11)",
    ),
    _e("13", "d2 d4 = rho cos(phi)", "brace, row 2", "d2*d4 = rho*cos(phi)", where=_W13),
    Printed(
        "13",
        "rho",
        "brace, row 3",
        "definition",
        "rho = sqrt((d2*d3)**2 + (d2*d4)**2)",
        note="defines rho",
    ),
    _e(
        "13",
        "sin(phi + theta3) = k",
        "last line",
        f"sin(phi + theta3) = {_SQ}/(2*rho) = k",
        where=_W13,
        note="the last '= k' defines k",
    ),
    _a(
        "13",
        "theta3",
        "line after (13)",
        "theta3 = atan2(k, pm*sqrt(1 - k**2)) - phi = atan2(k, pm*sqrt(1 - k**2)) - atan2(d3, d4)",
        where=_W13,
    ),
    # ---- eq. (14)
    _m("14", "(0T3)^-1", "first factor", _INV03, "14:(0T3)^-1"),
    Printed(
        "14",
        "3T6 = (0T3)^-1 0T6",
        "the whole equation",
        "chain",
        "T36 = inv(T03) * T06 = inv(T13) * inv(T01) * T06 = inv(T03) * P",
    ),
    # ---- unnumbered lines before eq. (15): elements (1,4), (2,4) of eq. (14)
    _e(
        "15",
        "line before (15), left 1",
        "line before (15), left brace, row 1",
        "c23*(c1*px + s1*py - d1) + s23*pz - d2*c2 = d2",
    ),
    _e(
        "15",
        "line before (15), left 2",
        "line before (15), left brace, row 2",
        "s23*(-c1*s23 - s1*py + d1) + c23*pz + d2*s3 = -d4",
    ),
    _e(
        "15",
        "line before (15), right 1",
        "line before (15), right brace, row 1",
        "(c1*px + s1*py - d1)*c23 + s23*pz = d3 + d2*c3",
    ),
    _e(
        "15",
        "line before (15), right 2",
        "line before (15), right brace, row 2",
        "(-c1*px - s1*py + d1)*s23 + c23*pz = -d4 - d2*s3",
    ),
    # ---- eq. (15): theta2
    Printed(
        "15", "a", "left brace, row 1", "definition", "c1*px + s1*py - d1 = a", note="defines a"
    ),
    Printed("15", "b", "left brace, row 2", "definition", "pz = b", note="defines b"),
    _e(
        "15",
        "c23",
        "right brace, row 1",
        "c23 = (a*(d3 + d2*c3) - b*(d4 + d2*s3))/(a**2 + b**2)",
        where=_W15,
    ),
    _e(
        "15",
        "s23",
        "right brace, row 2",
        "s23 = (b*(d3 + d2*c3) + a*(d4 + d2*s3))/(a**2 + b**2)",
        where=_W15,
    ),
    _a(
        "15",
        "theta23",
        "line after (15), left",
        "theta23 = atan2(s23, c23)",
        where=(("theta23", "theta2 + theta3"),),
    ),
    _a(
        "15",
        "theta2",
        "line after (15), right",
        "theta2 = theta23 - theta3",
        where=(("theta23", "theta2 + theta3"),),
    ),
    Printed(
        "15",
        "four theta2",
        "text after (15)",
        "prose",
        "分析可知, theta2 有 4 个值 (theta2 has 4 values)",
        custom="four_theta2",
    ),
    # ---- eq. (16): theta4
    _m(
        "16",
        "3T6",
        "line 1, left of the first '='",
        "[[c4*c5*c6 - s4*s6, -c4*c5*s6 - s4*c6, c4*s5, d3], [s5*c6, -s5*s6, -c5, -d4], "
        "[s4*c5*c6 + c4*s6, -s4*c5*s6 + c4*c6, s4*s5, 0], [0, 0, 0, 1]]",
        "16:3T6",
    ),
    _m("16", "(0T3)^-1 (line 1)", "line 1, first factor", _INV03, "14:(0T3)^-1"),
    Printed("16", "3T6 = (0T3)^-1 0T6", "line 1", "chain", "T36 = inv(T03) * P"),
    _m(
        "16",
        "(3T4)^-1",
        "line 2, first factor",
        "[[-c4, 0, -s4, d3*c4], [s4, 0, -c4, -d3*s4], [0, -1, 0, 0], [0, 0, 0, 1]]",
        "16:(3T4)^-1",
    ),
    _m("16", "(0T3)^-1 (line 2)", "line 2, second factor", _INV03, "14:(0T3)^-1"),
    Printed(
        "16",
        "4T6 = (3T4)^-1 (0T3)^-1 0T6",
        "line 2",
        "chain",
        "T46 = inv(T34) * inv(T03) * P",
        note=(
            "the line ends in a dangling '=' whose right-hand side is never printed "
            "(eq. 21 prints 4T6)"
        ),
    ),
    # ---- eqs. (17)-(18): theta4
    _e("17", "line 1", "brace, row 1", "c1*c23*r13 + s1*c23*r23 + s23*r33 = c4*s5"),
    _e("17", "line 2", "brace, row 2", "s1*r13 - c1*r23 = s4*s5"),
    _a(
        "18",
        "theta4",
        "the equation",
        "theta4 = atan2(s1*r13 - c1*r23, c1*c23*r13 + s1*c23*r23 + s23*r33)",
        domain=_S5_POS,
        note=(
            "holds where sin(theta5) > 0; for sin(theta5) < 0 it gives theta4 + pi, "
            "the flipped wrist of eq. (25)"
        ),
    ),
    Printed(
        "18",
        "singular wrist",
        "text after (18)",
        "prose",
        "theta5 = 0 时, 操作臂处于奇异位形, 此时关节轴 4 和关节轴 6 成一条直线 ... "
        "检查 theta4 的正切值的 2 个变量是否趋近于零 "
        "(at theta5 = 0 the arm is singular, axes 4 and 6 are collinear; detect it by both "
        "arguments of theta4's atan2 tending to 0)",
        custom="singular_wrist",
    ),
    # ---- eqs. (19)-(20): theta6
    _e("19", "line 1", "brace, row 1", "-c1*s23*r11 - s1*s23*r21 + c23*r31 = s5*c6"),
    _e("19", "line 2", "brace, row 2", "-c1*s23*r12 - s1*s23*r22 + c23*r32 = -s5*s6"),
    _a(
        "20",
        "theta6",
        "the equation",
        "theta6 = atan2(c1*s23*r12 + s1*s23*r22 - c23*r32, -c1*s23*r11 - s1*s23*r21 + c23*r31)",
        domain=_S5_POS,
        note=(
            "caveat, not an erratum: atan2(s5*s6, s5*c6) silently assumes sin(theta5) > 0; "
            "the flip (25) covers the other sign. The kit's numeric IK takes theta6 from row 2 "
            "of eq. (21) instead, which stays right at sin(theta5) = 0"
        ),
    ),
    # ---- eqs. (21)-(22): theta5
    Printed(
        "21",
        "4T6 = (0T4)^-1 0T6",
        "left of the matrix",
        "chain",
        "T46 = inv(T04) * T06 = inv(T34) * inv(T23) * inv(T12) * inv(T01) * T06 = inv(T04) * P",
    ),
    _m(
        "21",
        "4T6",
        "the matrix",
        "[[-c5*c6, c5*s6, -s5, 0], [-s6, -c6, 0, 0], [-s5*c6, s5*s6, c5, 0], [0, 0, 0, 1]]",
        "21:4T6",
    ),
    _m(
        "22",
        "(0T4)^-1",
        "first factor",
        "[[-c1*c23*c4 - s1*s4, -c4*s1*c23 + s4*c1, -s23*c4, c4*(d2*c3 + d1*c23) + d3*c4], "
        "[c1*c23*s4 - s1*c4, s4*s1*c23 + c4*c1, s23*s4, -s4*(d2*c3 + d1*c23) - d3*s4], "
        "[c1*s23, s1*s23, -c23, -(d2*s3 + d1*s23)], [0, 0, 0, 1]]",
        "22:(0T4)^-1",
    ),
    # ---- eqs. (23)-(24)
    _e(
        "23",
        "s5",
        "brace, row 1",
        "(c1*c23*c4 + s1*s4)*r13 + (c4*s1*c23 - s4*c1)*r23 + s23*c4*r33 = s5",
    ),
    _e("23", "c5", "brace, row 2", "c1*s23*r13 + s1*s23*r23 - c23*r33 = c5"),
    _a(
        "24",
        "theta5",
        "the equation",
        "theta5 = atan2(s5, c5)",
        where=(
            ("s5", "(c1*c23*c4 + s1*s4)*r13 + (c4*s1*c23 - s4*c1)*r23 + s23*c4*r33"),
            ("c5", "c1*s23*r13 + s1*s23*r23 - c23*r33"),
        ),
        note="s5 and c5 are the left-hand sides of eq. (23)",
    ),
    # ---- eq. (25): the wrist flip
    Printed(
        "25",
        "wrist flip",
        "the brace",
        "flip",
        "theta4_f = theta4 + 180*deg; theta5_f = -theta5; theta6_f = theta6 + 180*deg",
        note=(
            "the paper marks the flipped angles with a dot "
            "(which usually means a time derivative); read them as primes"
        ),
    ),
    # ---- eq. (26): the summary
    Printed(
        "26",
        "a",
        "first brace, row 1",
        "definition",
        "c1*px + s1*py - d1 = a",
        note="defines a (as eq. 15)",
    ),
    Printed("26", "b", "first brace, row 2", "definition", "pz = b", note="defines b (as eq. 15)"),
    _e(
        "26",
        "c23",
        "second brace, row 1",
        "c23 = (a*(d3 + d2*c3) - b*(d4 + d2*s3))/(a**2 + b**2)",
        where=_W15,
    ),
    _e(
        "26",
        "s23",
        "second brace, row 2",
        "s23 = (b*(d3 + d2*c3) + a*(d4 + d2*s3))/(a**2 + b**2)",
        where=_W15,
    ),
    _a(
        "26",
        "theta1",
        "second brace, row 3",
        "theta1 = atan2(py, px) or theta1 = atan2(py, px) - pi",
    ),
    _a(
        "26",
        "theta2",
        "second brace, row 4",
        "theta2 = atan2(s23, c23) - theta3",
        where=_W15
        + (
            ("c23", "(a*(d3 + d2*c3) - b*(d4 + d2*s3))/(a**2 + b**2)"),
            ("s23", "(b*(d3 + d2*c3) + a*(d4 + d2*s3))/(a**2 + b**2)"),
        ),
        note="c23 and s23 are the formulas of the rows above, in a and b",
    ),
    _a(
        "26",
        "theta3",
        "second brace, rows 5-6",
        "theta3 = atan2(k, pm*sqrt(1 - k**2)) - phi = atan2(k, pm*sqrt(1 - k**2)) - atan2(d3, d4)",
        where=_W13,
        note="k and phi are not defined in eq. (26); they are those of eq. (13)",
    ),
    _a(
        "26",
        "theta4",
        "second brace, row 7",
        "theta4 = atan2(s1*r13 - c1*r23, c1*c23*r13 + s1*c23*r23 + s23*r33)",
        domain=_S5_POS,
        note="holds where sin(theta5) > 0, as eq. (18)",
    ),
    _a(
        "26",
        "theta5",
        "second brace, rows 8-9",
        "theta5 = atan2((c1*c23*c4 + s1*s4)*r13 + (c4*s1*c23 - s4*c1)*r23 + s23*c4*r33, "
        "c1*s23*r13 + s1*s23*r23 - c23*r33)",
        note="the printed '\\' at the line break is a continuation mark, not an operator",
    ),
    _a(
        "26",
        "theta6",
        "second brace, rows 10-11",
        "theta6 = atan2(c1*s23*r12 + s1*s23*r22 - c23*r32, -c1*s23*r11 - s1*s23*r21 + c23*r31)",
        domain=_S5_POS,
        note="as eq. (20): assumes sin(theta5) > 0; the printed '\\' is a continuation mark",
    ),
)


#: The derivation step that each equation corresponds to (matrices name theirs in ``target``).
_STEP_OF = {
    f"6:{n}": f"6:{n}"
    for n in ("r11", "r12", "r13", "px", "r21", "r22", "r23", "py", "r31", "r32", "r33", "pz")
}
_STEP_OF.update(
    {
        "4:c23": "4:c23",
        "4:s23": "4:s23",
        "12:left, line 1": "12:element (1,4)",
        "12:left, line 2": "12:element (3,4)",
        "12:right, line 1": "12:element (1,4)",
        "12:right, line 2": "12:element (3,4)",
        "13:sum of squares": "13:sum of squares",
        "13:sin(phi + theta3) = k": "13:k",
        "13:theta3": "13:theta3",
        "15:line before (15), left 1": "15:element (1,4)",
        "15:line before (15), left 2": "15:element (2,4)",
        "15:line before (15), right 1": "15:element (1,4)",
        "15:line before (15), right 2": "15:element (2,4)",
        "15:c23": "15:c23",
        "15:s23": "15:s23",
        "15:theta2": "15:theta2",
        "15:four theta2": "15:theta2 (four values)",
        "11:phi = ...": "11:element (2,4)",
        "11:theta1 (middle)": "11:theta1",
        "11:theta1 (right)": "11:theta1",
        "17:line 1": "17:element (1,3)",
        "17:line 2": "17:element (3,3)",
        "18:theta4": "18:theta4",
        "19:line 1": "19:element (2,1)",
        "19:line 2": "19:element (2,2)",
        "20:theta6": "20:theta6",
        "23:s5": "23:s5",
        "23:c5": "23:c5",
        "24:theta5": "24:theta5",
        "25:wrist flip": "25:3T6 flipped",
        "26:c23": "15:c23",
        "26:s23": "15:s23",
        "26:theta1": "11:theta1",
        "26:theta2": "15:theta2",
        "26:theta3": "13:theta3",
        "26:theta4": "18:theta4",
        "26:theta5": "24:theta5",
        "26:theta6": "20:theta6",
    }
)
_STEP_OF.update({p.key: p.target for p in PRINTED if p.kind == "matrix"})
PRINTED = tuple(replace(p, step=_STEP_OF.get(p.key, "")) for p in PRINTED)


def _records(records) -> tuple:
    """``records`` as a tuple of :class:`Printed`, or a ConfigurationError."""
    if isinstance(records, (str, bytes)):
        records = None
    try:
        records = tuple(records)
    except TypeError:
        records = None
    if records is None or not all(isinstance(p, Printed) for p in records):
        raise ConfigurationError(
            "records must be a sequence of Printed records (labkit.symbolic.PRINTED, or a copy "
            "from altered(...))"
        )
    return records


def by_key(records=PRINTED) -> dict:
    """The records keyed ``"<eq>:<item>"`` (unique)."""
    records = _records(records)
    out = {p.key: p for p in records}
    if len(out) != len(records):
        seen, dup = set(), []
        for p in records:
            if p.key in seen and p.key not in dup:
                dup.append(p.key)
            seen.add(p.key)
        raise ConfigurationError(
            f"duplicate transcription keys {dup}: give each record a distinct (eq, item) pair"
        )
    return out


def altered(key: str, old: str, new: str, records=PRINTED) -> tuple:
    """A copy of the transcription with one record's text changed (for tests and exercises).

    >>> recs = altered("6:r13", "+ s1*s4*s5", "- s1*s4*s5")
    >>> by_key(recs)["6:r13"].printed
    'r13 = c1*(c23*c4*s5 + s23*c5) - s1*s4*s5'
    """
    records = _records(records)
    for name, v in (("key", key), ("old", old), ("new", new)):
        if not isinstance(v, str):
            raise ConfigurationError(f"{name} must be a string, got {v!r}")
    if not old:
        raise ConfigurationError("old must be a non-empty piece of the transcription")
    out = []
    found = False
    for p in records:
        if p.key == key:
            if old not in p.printed:
                raise ConfigurationError(
                    f"{old!r} is not in the transcription of {key}: {p.printed!r}; "
                    "pass a piece of that text, exactly as written"
                )
            p = replace(p, printed=p.printed.replace(old, new, 1))
            found = True
        out.append(p)
    if not found:
        keys = [p.key for p in records]
        same_eq = [k for k in keys if k.split(":")[0] == key.split(":")[0]]
        listed = (
            f"items of eq. {key.split(':')[0]}: {', '.join(same_eq)}"
            if same_eq
            else f"valid keys: {', '.join(keys)}"
        )
        raise ConfigurationError(f"no transcribed item {key!r}; keys are '<eq>:<item>', {listed}")
    return tuple(out)
