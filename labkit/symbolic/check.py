r"""The verdicts: each printed item of the paper (:mod:`labkit.symbolic.printed`) held to the
derivation.

The expression tools it uses (parsing, evaluation, the zero test, the edit search) are in
:mod:`labkit.symbolic.expressions`. Every printed item gets a :class:`Verdict`:

``holds``
    sympy proves it (polynomial identity in :math:`c_i, s_i` modulo :math:`c_i^2 + s_i^2 = 1`),
    or, where sympy cannot decide (``atan2``, square roots, angles modulo :math:`2\pi`), it holds
    at every one of :data:`N_POINTS` seeded random points to :data:`TOL`.
``erratum``
    It fails; ``corrected`` is the printed text with the smallest edit that makes it hold (one
    symbol replaced, one sign flipped, one factor deleted, one term inserted, or two such edits),
    and ``note`` says what changed, e.g. ``"-s1*c4*c6 should be -c4*c6"``.
``unverifiable``
    Prose or a bare definition: nothing to check, and the note says why.

Equations of the inverse kinematics hold "on the arm": the pose symbols :math:`r_{ij}, p`
are the derived forward kinematics (eq. 6) of random joint values, and the joint symbols are
those joint values. Everything is seeded (``numpy.random.default_rng(SEED)``), so the verdicts
are the same on every run.

Examples
--------
>>> from labkit.symbolic.check import check_paper
>>> v = {x.key: x for x in check_paper()}
>>> v["6:r12"].status, v["6:r12"].note
('erratum', '-s1*c4*c6 should be -c4*c6')
>>> v["6:r11"].status, v["6:r11"].method
('holds', 'symbolic')
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import wrap_angle
from labkit.symbolic import codegen, dh
from labkit.symbolic.derivation import _derivation
from labkit.symbolic.expressions import (
    POSE_NAMES,
    evaluate,
    evaluate_matrix,
    minimal_fix,
    parse,
    split_top,
    sstr,
    symbolic_zero,
    vocabulary,
)
from labkit.symbolic.printed import PRINTED, Printed, _records

__all__ = ["Verdict", "check_paper", "check_item", "summary", "N_POINTS", "TOL", "SEED"]

#: Random points per numeric check.
N_POINTS = 48
#: Absolute tolerance of a numeric check (all quantities are O(1): lengths in [0.2, 1]).
TOL = 1e-9
#: Seed of the random points.
SEED = 0
#: Range of the random lengths d1 .. d5.
LENGTH_RANGE = (0.2, 1.0)
#: The tool-pose symbols of eq. (7), ``n_x, o_x, a_x, t_x`` ... by row.
_TOOL_NAMES = [[f"{v}{ax}" for v in "noat"] for ax in "xyz"]


@dataclass(frozen=True)
class Verdict:
    """The verdict on one printed item; ``eq`` is the equation number as printed."""

    eq: str
    item: str
    place: str
    kind: str
    status: str
    printed: str
    corrected: str
    note: str
    method: str
    derived: str = ""

    @property
    def key(self) -> str:
        return f"{self.eq}:{self.item}"

    def to_dict(self) -> dict:
        return asdict(self)


# -- the random points ---------------------------------------------------------------------------
class _Env:
    """:data:`N_POINTS` seeded (:data:`SEED`) random joints and lengths, and everything derived
    from them.
    """

    def __init__(self, domain=()):
        n = N_POINTS
        rng = np.random.default_rng(SEED)
        th = rng.uniform(-np.pi, np.pi, size=(6, n))
        for name, lo, hi in domain:
            i = int(name[-1]) - 1
            th[i] = rng.uniform(lo, hi, size=n)
        dd = rng.uniform(*LENGTH_RANGE, size=(5, n))
        self.n = n
        self.values = {}
        v = self.values
        for i in range(6):
            v[dh.theta[i]] = th[i]
            v[dh.c[i + 1]] = np.cos(th[i])
            v[dh.s[i + 1]] = np.sin(th[i])
        for i in range(5):
            v[dh.d[i]] = dd[i]
        v[dh.c23] = np.cos(th[1] + th[2])
        v[dh.s23] = np.sin(th[1] + th[2])
        v[dh.theta23] = th[1] + th[2]
        # the generic symbols of eqs. (1)-(2)
        for name in ("theta", "theta_i", "alpha_im1"):
            v[dh.SYMBOLS[name]] = rng.uniform(-np.pi, np.pi, size=n)
        for name in ("a_im1", "d_i"):
            v[dh.SYMBOLS[name]] = rng.uniform(*LENGTH_RANGE, size=n)
        self.T_06 = codegen.pose_from_joints(th.T, dd)  # the derived eq. (6)
        for i in range(3):
            for j in range(4):
                v[dh.SYMBOLS[POSE_NAMES[i][j]]] = self.T_06[:, i, j]
        self.T_67 = evaluate_matrix(dh._link_matrices()["T67"], v, n)
        self.T_07 = self.T_06 @ self.T_67
        for i in range(3):
            for j in range(4):
                v[dh.SYMBOLS[_TOOL_NAMES[i][j]]] = self.T_07[:, i, j]
        self.theta = th
        self.d = dd

    def with_where(self, where):
        """Values with the item's own definitions evaluated in order (a copy)."""
        vals = dict(self.values)
        for name, text in where:
            vals[dh.SYMBOLS[name]] = evaluate(parse(text), vals)
        return vals


def _wrap(x):
    """How far apart angles of difference ``x`` are, modulo 2 pi, in [0, pi]."""
    return np.abs(wrap_angle(x))


# -- the checks, by kind --------------------------------------------------------------------------
def step_text(key: str, item: str = "") -> str:
    """A derivation step as one line of sympy text (``lhs = rhs``, a matrix as its rows)."""
    if not key:
        return ""
    e = _derivation()[key].expr
    if isinstance(e, sp.Equality):
        return f"{sp.sstr(e.lhs)} = {sp.sstr(e.rhs)}"
    if isinstance(e, sp.MatrixBase):
        return (
            "["
            + ", ".join("[" + ", ".join(sp.sstr(x) for x in e.row(i)) + "]" for i in range(e.rows))
            + "]"
        )
    if isinstance(e, tuple):
        return " or ".join(sp.sstr(x) for x in e)
    return f"{item} = {sp.sstr(e)}" if item.startswith(("r", "p", "theta")) else sp.sstr(e)


def _verdict(p: Printed, status, corrected="", note="", method="", own_note=True):
    notes = [x for x in (note, p.note if own_note else "") if x]
    name = p.item.split(" ")[0] if p.kind in ("equation", "angle") else ""
    return Verdict(
        p.eq,
        p.item,
        p.place,
        p.kind,
        status,
        p.printed,
        corrected,
        "; ".join(notes),
        method,
        step_text(p.step, name),
    )


@lru_cache(maxsize=None)
def _env(domain) -> _Env:
    return _Env(domain)


def _check_matrix(p: Printed) -> Verdict:
    M = parse(p.printed)
    target = _derivation()[p.target].expr
    env = _env(p.domain)
    vals = env.values
    fixes, proved, bad = [], True, []
    corrected = [list(row) for row in M]
    for i in range(4):
        for j in range(4):
            e, t = sp.sympify(M[i][j]), sp.sympify(target[i, j])
            res = np.max(np.abs(evaluate(e, vals) - evaluate(t, vals)))
            if res < TOL:
                proved = proved and bool(symbolic_zero(e - t))
                continue
            bad.append((i, j))
            fix = minimal_fix(
                [e],
                lambda s, t=t: float(np.max(np.abs(evaluate(s[0], vals) - evaluate(t, vals)))),
                vocabulary([e, t]),
                signed=lambda s, t=t: evaluate(s[0], vals) - evaluate(t, vals) + np.zeros(env.n),
                tol=TOL,
                seed=SEED,
            )
            if fix is None:
                corrected[i][j] = t
                fixes.append(f"element ({i + 1},{j + 1}): {sstr(e)} should be {sstr(t)}")
            else:
                corrected[i][j] = fix[0][0]
                fixes.append(f"element ({i + 1},{j + 1}): {fix[1]}")
    if not bad:
        return _verdict(p, "holds", method="symbolic" if proved else f"numeric ({env.n} points)")
    text = "[" + ", ".join("[" + ", ".join(sstr(x) for x in row) + "]" for row in corrected) + "]"
    return _verdict(
        p,
        "erratum",
        text,
        "; ".join(fixes),
        f"numeric ({env.n} points), against derivation {p.target}",
    )


def _sides_of(text: str) -> list:
    return [parse(x) for x in split_top(text, "=")]


def _check_equation(p: Printed, text: str | None = None) -> Verdict:
    text = p.printed if text is None else text
    sides = _sides_of(text)
    env = _env(p.domain)
    vals = env.with_where(p.where)
    subs = [(dh.SYMBOLS[name], parse(t)) for name, t in p.where]

    def sym(e):
        for s_, v in reversed(subs):
            e = e.xreplace({s_: v})
        return e

    fixes, proved = [], True
    new_sides = list(sides)
    for k in range(1, len(sides)):
        pair = [sides[0], sides[k]]

        def signed(s):
            cache = {}
            return evaluate(s[0], vals, cache) - evaluate(s[1], vals, cache) + np.zeros(env.n)

        def residual(s):
            r_ = signed(s)
            return float(np.max(np.abs(r_))) if np.all(np.isfinite(r_)) else np.inf

        if residual(pair) < TOL:
            z = symbolic_zero(sym(pair[0] - pair[1]), on_arm=True)
            proved = proved and bool(z)
            continue
        fix = minimal_fix(pair, residual, vocabulary(pair), signed=signed, tol=TOL, seed=SEED)
        if fix is None:
            fixes.append(f"'{sstr(pair[0])} = {sstr(pair[1])}' does not hold")
        else:
            new_sides[0], new_sides[k] = fix[0]
            fixes.append(fix[1])
    if not fixes:
        return _verdict(p, "holds", method="symbolic" if proved else f"numeric ({env.n} points)")
    return _verdict(
        p,
        "erratum",
        " = ".join(sstr(x) for x in new_sides),
        "; ".join(fixes),
        f"numeric ({env.n} points)",
    )


def _check_angle(p: Printed) -> Verdict:
    env = _env(p.domain)
    vals = env.with_where(p.where)
    pm = dh.SYMBOLS["pm"]
    alts = [_sides_of(a) for a in split_top(p.printed, " or ")]
    best = np.full(env.n, np.inf)
    for sign in (1.0, -1.0):
        v = dict(vals)
        v[pm] = np.full(env.n, sign)
        for sides in alts:
            first = evaluate(sides[0], v)
            worst = np.zeros(env.n)
            for other in sides[1:]:
                worst = np.maximum(worst, _wrap(first - evaluate(other, v)))
            best = np.minimum(best, np.where(np.isfinite(worst), worst, np.inf))
    what = "an equation between angles, compared modulo 2 pi"
    if len(alts) > 1 or p.printed.count("pm"):
        what += ", for the best of its alternatives at each point"
    if np.max(best) < TOL:
        return _verdict(p, "holds", note="", method=f"numeric ({env.n} points; {what})")
    if len(alts) == 1 and "pm" not in p.printed:
        sides = alts[0]
        fixes, new_sides = [], list(sides)
        for k in range(1, len(sides)):
            pair = [sides[0], sides[k]]

            def residual(s):
                r_ = _wrap(evaluate(s[0], vals) - evaluate(s[1], vals))
                return float(np.max(r_)) if np.all(np.isfinite(r_)) else np.inf

            if residual(pair) < TOL:
                continue
            fix = minimal_fix(pair, residual, vocabulary(pair), tol=TOL, seed=SEED)
            if fix is None:
                fixes.append(f"'{sstr(pair[0])} = {sstr(pair[1])}' does not hold")
            else:
                new_sides[0], new_sides[k] = fix[0]
                fixes.append(fix[1])
        return _verdict(
            p,
            "erratum",
            " = ".join(sstr(x) for x in new_sides),
            "; ".join(fixes),
            f"numeric ({env.n} points)",
        )
    bad = int(np.sum(best >= TOL))
    return _verdict(
        p,
        "erratum",
        "",
        f"no alternative holds at {bad} of {env.n} points",
        f"numeric ({env.n} points)",
    )


@lru_cache(maxsize=None)
def _named_matrices():
    """The matrices a printed chain may name: the links (eq. 3), the products the derivation
    already made (eqs. 5, 10, 21), and the pose matrices P (eq. 5) and Q (eq. 7)."""
    L = dh._link_matrices()
    st = _derivation()
    names = {f"T{i}{i + 1}": L[f"T{i}{i + 1}"] for i in range(7)}
    names["T13"] = st["5:T13"].expr
    names["T03"] = st["5:T03"].expr
    names["T36"] = st["5:T36"].expr
    names["T06"] = st["5:T06"].expr
    names["T16"] = st["10:1T6"].expr
    names["T46"] = st["21:4T6"].expr
    names["T04"] = names["T03"] * L["T34"]  # not a step of the derivation
    names["T07"] = names["T06"] * L["T67"]
    names["P"] = dh.pose_matrix()
    names["Q"] = dh.tool_pose_matrix()
    return names


def _check_chain(p: Printed) -> Verdict:
    env = _env(p.domain)
    named = _named_matrices()
    mats = {k: evaluate_matrix(sp.Matrix(v), env.values, env.n) for k, v in named.items()}

    def side(text):
        out = np.broadcast_to(np.eye(4), (env.n, 4, 4))
        for tok in split_top(text, "*"):
            m = re.fullmatch(r"inv\((\w+)\)|(\w+)", tok.strip())
            if m is None:
                raise ValueError(f"cannot read matrix factor {tok!r} in {p.key}")
            M = mats[m.group(1) or m.group(2)]
            out = out @ (np.linalg.inv(M) if m.group(1) else M)
        return out

    parts = split_top(p.printed, "=")
    first = side(parts[0])
    bad = [x for x in parts[1:] if np.max(np.abs(side(x) - first)) >= TOL]
    if not bad:
        return _verdict(
            p, "holds", method=f"numeric ({env.n} points; the product of the derived matrices)"
        )
    return _verdict(
        p, "erratum", "", "; ".join(f"{parts[0]} != {x}" for x in bad), f"numeric ({env.n} points)"
    )


def _check_flip(p: Printed) -> Verdict:
    env = _env(p.domain)
    th = env.theta.copy()
    vals = env.values
    for line in split_top(p.printed, ";"):
        lhs, rhs = _sides_of(line)
        j = int(str(lhs)[5]) - 1
        th[j] = evaluate(rhs, vals) + np.zeros(env.n)
    T = codegen.pose_from_joints(th.T, env.d)
    err = float(np.max(np.abs(T - env.T_06)))
    if err < TOL:
        return _verdict(
            p,
            "holds",
            method=f"numeric ({env.n} points): FK of the flipped joints equals FK of the joints",
        )
    return _verdict(
        p,
        "erratum",
        "theta4_f = theta4 + 180*deg; theta5_f = -theta5; theta6_f = theta6 + 180*deg",
        f"the flipped joints do not reach the same pose (max error {err:.3g})",
        f"numeric ({env.n} points)",
    )


def _check_garbled(p: Printed) -> Verdict:
    proxies = [
        Printed(p.eq, p.item, p.place, "equation", line, where=p.where, domain=p.domain)
        for line in p.reading
    ]
    sub = [_check_equation(q) for q in proxies]
    ok = all(v.status == "holds" for v in sub)
    how = (
        "its intended reading holds"
        if ok
        else "even its intended reading fails: " + "; ".join(v.note for v in sub)
    )
    reading = "; ".join(p.reading)
    literal = p.printed.rstrip().rstrip("=").rstrip()
    if "=" in literal:  # what the page says if one ignores the dangling '='
        lit = _check_equation(
            Printed(p.eq, p.item, p.place, "equation", literal, where=p.where, domain=p.domain)
        )
        how += f"; read literally without the dangling '=', '{literal}' " + (
            "happens to hold on the arm, because the run-in terms vanish there"
            if lit.status == "holds"
            else "does not hold"
        )
    return _verdict(
        p,
        "erratum",
        reading,
        own_note=False,
        note=f"garbled ({p.note}); read as '{reading}', {how}",
        method="typography; the reading checked: " + ", ".join(v.method for v in sub),
    )


def _custom_wrist_origins(p):
    L = dh._link_matrices()
    zero = all(L[k][i, 3] == 0 for k in ("T45", "T56") for i in range(3))
    return _verdict(
        p,
        "holds" if zero else "erratum",
        note="4T5 and 5T6 have zero translation (eq. 3)",
        method="symbolic",
    )


def _custom_singular_wrist(p):
    T46 = _derivation()["21:4T6"].expr
    z6 = T46[:3, 2].xreplace({dh.s[5]: 0, dh.c[5]: 1})
    st = _derivation()
    args = [st["17:element (1,3)"].expr.rhs, st["17:element (3,3)"].expr.rhs]
    vanish = all(sp.sympify(a).xreplace({dh.s[5]: 0}) == 0 for a in args)
    ok = list(z6) == [0, 0, 1] and vanish
    return _verdict(
        p,
        "holds" if ok else "erratum",
        note=(
            "at theta5 = 0, z6 = z4 (4T6 of eq. 21) and both arguments "
            "c4*s5, s4*s5 of eq. (18) vanish"
        ),
        method="symbolic",
    )


def _custom_four_theta2(p):
    env = _env(p.domain)
    v = env.values
    d1, d2, d3, d4 = (v[dh.d[i]] for i in range(4))
    px_, py_, pz_ = v[dh.px], v[dh.py], v[dh.pz]
    # theta1 (eq. 11), theta3 (eq. 13), theta2 (eq. 15) of the 2 x 2 shoulder/elbow branches,
    # by the lambdified derivation (the wrist choice, the last bit of the branch index, is
    # irrelevant)
    Q, valid = codegen.joints_from_pose(env.T_06, env.d)
    sols = []
    for b in (0, 2, 4, 6):
        th1, th2, th3 = Q[:, b, 0], Q[:, b, 1], Q[:, b, 2]
        # each (theta1, theta2, theta3) must put the wrist centre where it is (eq. 12)
        x = d3 * np.cos(th2 + th3) + d4 * np.sin(th2 + th3) + d2 * np.cos(th2) + d1
        z = d3 * np.sin(th2 + th3) - d4 * np.cos(th2 + th3) + d2 * np.sin(th2)
        ok = (
            valid[:, b]
            & (np.abs(x * np.cos(th1) - px_) < 1e-9)
            & (np.abs(x * np.sin(th1) - py_) < 1e-9)
            & (np.abs(z - pz_) < 1e-9)
        )
        sols.append(np.where(ok, th2, np.nan))
    S = np.array(sols)
    n_sol = np.sum(np.isfinite(S), axis=0)
    reach4 = n_sol == 4
    distinct = np.array(
        [len({round(float(x), 9) for x in S[:, i]}) == 4 for i in np.flatnonzero(reach4)]
    )
    if reach4.any() and distinct.all() and n_sol.max() <= 4:
        return _verdict(
            p,
            "holds",
            note=(
                "2 theta1 x 2 theta3 give 4 distinct theta2 "
                "wherever all four branches are within reach "
                f"({int(reach4.sum())} of {env.n} random poses); "
                "elsewhere fewer (the back-reach branch is shorter when d1 > 0)"
            ),
            method=f"numeric ({env.n} points)",
        )
    return _verdict(
        p,
        "erratum",
        note="the branches do not give 4 distinct theta2",
        method=f"numeric ({env.n} points)",
    )


_CUSTOM = {
    "wrist_origins": _custom_wrist_origins,
    "singular_wrist": _custom_singular_wrist,
    "four_theta2": _custom_four_theta2,
}


def check_item(p: Printed) -> Verdict:
    """The verdict on one printed item."""
    if p.kind == "matrix":
        return _check_matrix(p)
    if p.kind == "equation":
        return _check_equation(p)
    if p.kind == "angle":
        return _check_angle(p)
    if p.kind == "chain":
        return _check_chain(p)
    if p.kind == "flip":
        return _check_flip(p)
    if p.kind == "garbled":
        return _check_garbled(p)
    if p.kind == "definition":
        return _verdict(p, "unverifiable", note="a bare definition, nothing to check", method="-")
    if p.kind == "prose":
        if p.custom:
            return _CUSTOM[p.custom](p)
        return _verdict(p, "unverifiable", note="prose", method="-")
    raise ValueError(f"unknown kind {p.kind!r} of {p.key}")


@lru_cache(maxsize=8)
def _check_all(records: tuple) -> tuple:
    return tuple(check_item(p) for p in records)


def check_paper(records=None) -> list[Verdict]:
    """Verdicts on every transcribed item (default: :data:`labkit.symbolic.printed.PRINTED`),
    in order.

    Cached: the second call with the same records is free.

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``records`` is not a sequence of :class:`~labkit.symbolic.printed.Printed` records.
    """
    return list(_check_all(PRINTED if records is None else _records(records)))


def summary(verdicts) -> dict:
    """Counts by status, e.g. ``{"holds": 80, "erratum": 7, "unverifiable": 7}``.

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``verdicts`` is not a sequence of :class:`Verdict` (the output of :func:`check_paper`).
    """
    try:
        verdicts = list(verdicts)
    except TypeError:
        verdicts = None
    if verdicts is None or not all(isinstance(v, Verdict) for v in verdicts):
        raise ConfigurationError("verdicts must be a sequence of Verdict, as check_paper() returns")
    out = {"holds": 0, "erratum": 0, "unverifiable": 0}
    for v in verdicts:
        out[v.status] += 1
    return out
