"""The expression tools on hand-made identities: parsing in printed order, the zero test, the edit
search (independent of the paper's transcription)."""

import numpy as np

from labkit.symbolic import dh
from labkit.symbolic.expressions import (
    evaluate,
    minimal_fix,
    parse,
    split_top,
    sstr,
    symbolic_zero,
    vocabulary,
)

TOL = 1e-9


def _values(n=32, seed=3):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-np.pi, np.pi, size=(6, n))
    v = {dh.theta[i]: th[i] for i in range(6)}
    v.update({dh.c[i + 1]: np.cos(th[i]) for i in range(6)})
    v.update({dh.s[i + 1]: np.sin(th[i]) for i in range(6)})
    v[dh.c23], v[dh.s23] = np.cos(th[1] + th[2]), np.sin(th[1] + th[2])
    return v


def test_parse_keeps_the_printed_order_and_split_top_respects_brackets():
    assert sstr(parse("s2*c1 - (c3 + s3)")) == "s2*c1 - (c3 + s3)"
    assert split_top("a = atan2(b, c = d) = e", "=") == ["a", "atan2(b, c = d)", "e"]


def test_the_zero_test_decides_identities_modulo_c2_plus_s2():
    assert symbolic_zero(parse("c1**2 + s1**2 - 1")) is True
    # cos(theta2 + theta3) written out: true, and false with one sign flipped
    assert symbolic_zero(parse("c23 - (c2*c3 - s2*s3)")) is True
    assert symbolic_zero(parse("c23 - (c2*c3 + s2*s3)")) is False
    assert symbolic_zero(parse("atan2(s1, c1) - theta1")) is None  # not a polynomial: undecided


def test_the_edit_search_finds_a_flipped_sign_and_says_so():
    v = _values()
    sides = [parse("c23"), parse("c2*c3 + s2*s3")]  # the misprint: + should be -

    def signed(s):
        return evaluate(s[0], v) - evaluate(s[1], v)

    def residual(s):
        return float(np.max(np.abs(signed(s))))

    assert residual(sides) > 0.1
    new, note = minimal_fix(sides, residual, vocabulary(sides), signed=signed, tol=TOL, seed=0)
    assert residual(new) < TOL
    assert note == "s2*s3 should be -s2*s3"
    # an identity that no single or double edit repairs: no fix claimed
    far = [parse("c23"), parse("s1 + s4 + s5 + s6")]
    assert minimal_fix(far, residual, vocabulary(far), tol=TOL, seed=0) is None
