r"""Tools on the paper's expressions: parse a transcription, evaluate it, decide that it is zero,
find the smallest edit that makes it hold.

* :func:`parse` reads sympy syntax unevaluated, so a printed expression keeps its printed order
  (and its misprints); :func:`split_top` splits a line on ``=``, ``or``, ``;`` outside brackets;
  :func:`sstr` prints an expression back in that order.
* :func:`evaluate` and :func:`evaluate_matrix` compute an (unevaluated) expression on arrays of
  values, one per random point.
* :func:`symbolic_zero` decides an identity in :math:`c_i, s_i` exactly: polynomials are reduced
  modulo :math:`c_i^2 + s_i^2 - 1` (a Groebner basis); ``on_arm`` first puts the derived forward
  kinematics (eq. 6) for the pose symbols.
* :func:`minimal_fix` searches the single edits (a symbol replaced, a sign flipped, a factor or
  term deleted, a term inserted) and pairs of them for the smallest one that makes a residual
  vanish; :mod:`labkit.symbolic.check` turns what it finds into an erratum.

Examples
--------
>>> from labkit.symbolic.expressions import parse, sstr, symbolic_zero
>>> e = parse("c1*c2 - s1*s2")
>>> sstr(e)
'c1*c2 - s1*s2'
>>> symbolic_zero(parse("c1**2 + s1**2 - 1"))
True
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np
import sympy as sp
from sympy.parsing.sympy_parser import parse_expr

from labkit.symbolic import dh
from labkit.symbolic.derivation import _derivation

__all__ = [
    "parse",
    "split_top",
    "sstr",
    "evaluate",
    "evaluate_matrix",
    "symbolic_zero",
    "vocabulary",
    "minimal_fix",
    "POSE_NAMES",
]

_FUNCS = {"atan2": sp.atan2, "sqrt": sp.sqrt, "cos": sp.cos, "sin": sp.sin, "pi": sp.pi}
_LOCAL = {**dh.SYMBOLS, **_FUNCS}
#: The pose symbols of eq. (5), ``POSE_NAMES[i][j]`` for element (i + 1, j + 1).
POSE_NAMES = [
    ["r11", "r12", "r13", "px"],
    ["r21", "r22", "r23", "py"],
    ["r31", "r32", "r33", "pz"],
]


# -- parsing -----------------------------------------------------------------------------------
def parse(text: str):
    """Parse a transcription fragment (sympy syntax, unevaluated, so the printed order stays)."""
    # keep a printed "-(x + y)" as a negated sum (the parser would distribute the minus)
    text = re.sub(r"(^|[\[,(=]\s*)-\(", r"\1-1*(", text)
    return parse_expr(text, local_dict=dict(_LOCAL), evaluate=False)


def split_top(text: str, sep: str) -> list[str]:
    """Split on ``sep`` outside brackets."""
    parts, depth, cur, i = [], 0, "", 0
    while i < len(text):
        ch = text[i]
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if depth == 0 and text.startswith(sep, i):
            parts.append(cur.strip())
            cur = ""
            i += len(sep)
            continue
        cur += ch
        i += 1
    parts.append(cur.strip())
    return parts


def sstr(e) -> str:
    s = sp.sstr(e, order="none")
    return re.sub(r"(^|[\s(\[,=+])\(-(\w+)\)\*", r"\1-\2*", s)


# -- evaluation --------------------------------------------------------------------------------
def evaluate(e, values, cache=None) -> np.ndarray:
    """Evaluate a (possibly unevaluated) sympy expression on arrays of values."""
    if cache is not None and e in cache:
        return cache[e]
    if e in values:
        out = values[e]
    elif e.is_Number or e is sp.pi or e.is_NumberSymbol:
        out = float(e)
    elif e.is_Symbol:
        raise KeyError(f"no value for symbol {e}")
    else:
        args = [evaluate(a, values, cache) for a in e.args]
        with np.errstate(all="ignore"):
            if e.is_Add:
                out = sum(args[1:], args[0])
            elif e.is_Mul:
                out = args[0]
                for a in args[1:]:
                    out = out * a
            elif e.is_Pow:
                out = np.power(np.asarray(args[0], dtype=float), args[1])
            elif isinstance(e, sp.atan2):
                out = np.arctan2(args[0], args[1])
            elif isinstance(e, sp.cos):
                out = np.cos(args[0])
            elif isinstance(e, sp.sin):
                out = np.sin(args[0])
            elif isinstance(e, sp.atan):
                out = np.arctan(args[0])
            else:
                raise TypeError(f"cannot evaluate {e.func.__name__}")
    if cache is not None:
        cache[e] = out
    return out


def evaluate_matrix(M, values, n) -> np.ndarray:
    out = np.zeros((n, 4, 4))
    for i in range(4):
        for j in range(4):
            out[:, i, j] = evaluate(sp.sympify(M[i, j]), values)
    return out


# -- the zero test ------------------------------------------------------------------------------
_GENS = [dh.c[i] for i in range(1, 7)] + [dh.s[i] for i in range(1, 7)]
_IDEAL = [dh.c[i] ** 2 + dh.s[i] ** 2 - 1 for i in range(1, 7)]


@lru_cache(maxsize=None)
def _fk_subs() -> dict:
    st = _derivation()
    return {dh.SYMBOLS[n]: st[f"6:{n}"].expr for row in POSE_NAMES for n in row}


def symbolic_zero(e, on_arm: bool = False):
    """True if ``e`` is identically 0, False if it is not, None if sympy cannot decide.

    Polynomials in :math:`c_i, s_i` are reduced modulo :math:`c_i^2 + s_i^2 - 1` (a Groebner
    basis), which decides them exactly; ``on_arm`` first substitutes the pose by the FK.
    """
    e = sp.numer(sp.together(sp.sympify(e)))  # a rational identity is its numerator's
    if on_arm:
        e = e.xreplace(_fk_subs())
    e = dh.shorthand(sp.expand_trig(sp.expand(dh.expand_shorthand(e))))
    e = sp.expand(dh.expand_shorthand(e))
    if e == 0:
        return True
    num = sp.numer(sp.together(e))
    if (
        num.has(sp.Function)
        or num.has(sp.Pow)
        and any(not (p.exp.is_Integer and p.exp > 0) for p in num.atoms(sp.Pow))
    ):
        return None
    gens = [g for g in _GENS if num.has(g)] + sorted(num.free_symbols - set(_GENS), key=str)
    if not gens:
        return bool(num == 0)
    ideal = [
        g for g, cc in zip(_IDEAL, _GENS[:6]) if cc in gens or dh.s[_GENS.index(cc) + 1] in gens
    ]
    rem = sp.reduced(sp.expand(num), ideal, *gens)[1] if ideal else num
    return bool(sp.expand(rem) == 0)


# -- the smallest edit that makes a failing item hold ---------------------------------------------
def _get(e, path):
    for i in path:
        e = e.args[i]
    return e


def _rebuild(node, args):
    try:
        return node.func(*args, evaluate=False)
    except TypeError:
        return node.func(*args)


def _set(e, path, new):
    if not path:
        return new
    args = list(e.args)
    args[path[0]] = _set(args[path[0]], path[1:], new)
    return _rebuild(e, args)


def _paths(e, path=()):
    yield path, e
    for i, a in enumerate(e.args):
        yield from _paths(a, path + (i,))


_FAMILIES = (
    [dh.c[i] for i in range(1, 7)] + [dh.c23],
    [dh.s[i] for i in range(1, 7)] + [dh.s23],
    list(dh.d),
    [dh.px, dh.py, dh.pz],
    [dh.r[i][j] for i in (1, 2, 3) for j in (1, 2, 3)],
)


def vocabulary(exprs) -> list:
    present = set()
    for e in exprs:
        present |= sp.sympify(e).free_symbols
    vocab = set(present)
    for fam in _FAMILIES:
        if present & set(fam):
            vocab |= set(fam)
    return sorted(vocab, key=str)


def _display_path(sides, side, path):
    """Go up from the edited node to the smallest enclosing term (a product and its sign)."""
    root = sides[side]
    while path and _get(root, path[:-1]).is_Mul:
        path = path[:-1]
    return path


def _candidates(sides, vocab):
    """Single edits: (side, path of the changed node, new node, label)."""
    out = []
    for side, root in enumerate(sides):
        for path, node in _paths(root):
            if node.is_Symbol:
                for v in vocab:
                    if v != node:
                        out.append((side, path, v))
            elif node.is_Number:
                for v in vocab:
                    out.append((side, path, v))
                    out.append((side, path, sp.Mul(-1, v, evaluate=False)))
            if node.is_Mul and node.args[0] == -1:
                rest = node.args[1:]
                out.append((side, path, rest[0] if len(rest) == 1 else _rebuild(node, rest)))
            elif not node.is_Number:
                out.append((side, path, sp.Mul(-1, node, evaluate=False)))
            if (node.is_Mul or node.is_Add) and len(node.args) >= 2:
                for i in range(len(node.args)):
                    rest = node.args[:i] + node.args[i + 1 :]
                    out.append((side, path, rest[0] if len(rest) == 1 else _rebuild(node, rest)))
            if node.is_Add or not path:
                for v in vocab:
                    for t in (v, sp.Mul(-1, v, evaluate=False)):
                        args = (node.args if node.is_Add else (node,)) + (t,)
                        out.append((side, path, sp.Add(*args, evaluate=False)))
    return out


def _describe(sides, edits) -> tuple[list, str]:
    new_sides = list(sides)
    for side, path, new in edits:
        new_sides[side] = _set(new_sides[side], path, new)
    notes = []
    for side, path, new in edits:
        dpath = _display_path(sides, side, path)
        before = _get(sides[side], dpath)
        after = _get(_set(sides[side], path, new), dpath)
        notes.append(f"{sstr(before)} should be {sstr(after)}")
    return new_sides, "; ".join(notes)


def minimal_fix(sides, residual, vocab, signed=None, *, tol: float, seed: int):
    """The smallest edit of ``sides`` (a list of expressions) that makes ``residual`` vanish.

    ``residual(sides)`` returns the worst absolute residual over the random points;
    ``signed(sides)``, if given, the signed residual vector, used to search pairs of edits in
    different terms (whose effects add). An edit works if its residual is below ``tol``; pairs
    are matched on a random projection drawn from ``seed``. Returns ``(new_sides, description)``
    or None.
    """
    cands = _candidates(sides, vocab)
    fixes = []
    vecs = []
    for k, (side, path, new) in enumerate(cands):
        trial = list(sides)
        trial[side] = _set(trial[side], path, new)
        try:
            res = residual(trial)
        except (TypeError, KeyError, ValueError):
            continue
        if res < tol:
            new_sides, desc = _describe(sides, [(side, path, new)])
            fixes.append((len(desc), -len(path), k, new_sides, desc))
        elif signed is not None and np.isfinite(res):
            vecs.append((k, signed(trial)))
    if fixes:
        fixes.sort(key=lambda f: f[:3])  # shortest description, then the deepest edit
        return fixes[0][3], fixes[0][4]
    if signed is None or not vecs:
        return None
    R0 = signed(list(sides))
    idx = np.array([k for k, _ in vecs])
    D = np.array([v for _, v in vecs]) - R0
    keys = [(cands[k][0], cands[k][1][:1] if sides[cands[k][0]].is_Add else ()) for k in idx]
    w = np.random.default_rng(seed).normal(size=D.shape[1])
    proj = D @ w
    scale = 1e-6
    table: dict[int, list[int]] = {}
    for i, pr in enumerate(proj):
        table.setdefault(int(np.round(pr / scale)), []).append(i)
    best = None
    target = -(R0 @ w)
    for i, pr in enumerate(proj):
        want = int(np.round((target - pr) / scale))
        for key in (want - 1, want, want + 1):
            for j in table.get(key, ()):
                if j <= i or keys[i] == keys[j]:
                    continue
                if np.max(np.abs(R0 + D[i] + D[j])) < tol:
                    e1, e2 = cands[idx[i]], cands[idx[j]]
                    new_sides, desc = _describe(sides, [e1, e2])
                    if residual(new_sides) < tol and (best is None or len(desc) < len(best[1])):
                        best = (new_sides, desc)
    return best
