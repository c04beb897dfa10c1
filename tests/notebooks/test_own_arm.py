"""Notebook 04b's checks: the right answer passes, each typical wrong answer fails with the hint
that names it (standard vs modified DH, degrees, a twist's sign, a and d swapped, the offset)."""

from __future__ import annotations

import numpy as np
import pytest

from labkit import checks
from labkit.checks.own_arm import fk_standard_reference, irb120_rows
from labkit.kinematics import SerialArm, link_transform_modified, link_transform_standard


def _arm(change=None, convention="standard", row=None):
    rows = irb120_rows()
    for k, r in enumerate(rows):
        if change is not None and (row is None or k == row):
            change(r)
    return lambda: SerialArm.from_dh(rows, convention=convention)


def _degrees(r):
    r["alpha"], r["offset"] = np.degrees(r["alpha"]), np.degrees(r["offset"])


def _no_offset(r):
    r["offset"] = 0.0


def _swap(r):
    r["a"], r["d"] = r["d"], r["a"]


def _flip(r):
    r["alpha"] = -r["alpha"]


def test_the_irb120_passes_as_an_arm_or_its_rows():
    assert checks.check_irb120_arm(_arm(), raise_on_fail=False).passed
    # a function returning the rows (the kit's own irb120_rows handed in is refused as the kit's)
    assert checks.check_irb120_arm(lambda: irb120_rows(), raise_on_fail=False).passed
    assert not checks.check_irb120_arm(irb120_rows, raise_on_fail=False).passed


@pytest.mark.parametrize(
    "student, hint",
    [
        (_arm(convention="modified"), "modified (Craig) convention"),
        (_arm(_degrees), "angles are in degrees"),
        (_arm(_no_offset), "joint offset is missing"),
        (_arm(_swap, row=0), "row 1: a and d are swapped"),
        (_arm(_swap, row=2), "row 3: a and d are swapped"),
        (_arm(_flip), "every alpha has the wrong sign"),
        (_arm(_flip, row=3), "row 4: alpha has the wrong sign"),
    ],
)
def test_irb120_mistakes_get_their_hint(student, hint):
    res = checks.check_irb120_arm(student, raise_on_fail=False)
    assert res.status == "failed" and hint in (res.hint or ""), res


def test_irb120_two_slips_at_once_fail_without_a_wrong_hint():
    rows = irb120_rows()
    _swap(rows[0])
    _flip(rows[3])
    res = checks.check_irb120_arm(
        lambda: SerialArm.from_dh(rows, convention="standard"), raise_on_fail=False
    )
    assert res.status == "failed" and res.hint is None


def _product(rows, q, link, offsets=True, reverse=False):
    As = [
        link(r["a"], r["alpha"], r["d"], qi + (r["offset"] if offsets else 0.0))
        for r, qi in zip(rows, q)
    ]
    T = np.eye(4)
    for A in reversed(As) if reverse else As:
        T = T @ A
    return T


@pytest.mark.parametrize(
    "student, hint",
    [
        (lambda rows, q: _product(rows, q, link_transform_modified), "modified (Craig)"),
        (
            lambda rows, q: _product(rows, q, link_transform_standard, offsets=False),
            "offsets are missing",
        ),
        (
            lambda rows, q: _product(rows, q, link_transform_standard, reverse=True),
            "wrong order",
        ),
    ],
)
def test_fk_standard_mistakes_get_their_hint(student, hint):
    res = checks.check_fk_standard(student, raise_on_fail=False)
    assert res.status == "failed" and hint in (res.hint or ""), res


def test_fk_standard_right_answer_passes_and_matches_the_arm():
    def fk(rows, q):
        return _product(rows, q, link_transform_standard)

    assert checks.check_fk_standard(fk, raise_on_fail=False).passed
    rows = irb120_rows()
    q = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    assert np.allclose(
        fk_standard_reference(rows, q), SerialArm.from_dh(rows, convention="standard").fk(q)
    )
