"""The checks on the fixed set of typical mistakes (tests/checks/typical_mistakes.py): every one
is caught, no hint names a mistake the student did not make, and every class of mistake is named.
"""

from collections import defaultdict

import pytest

from benchmarks.hint_rate import outcome
from labkit import checks
from tests.checks.typical_mistakes import MISTAKES


@pytest.fixture(scope="module")
def outcomes():
    return {
        t.id: (t, outcome(t, getattr(checks, t.check)(t.fn, raise_on_fail=False))) for t in MISTAKES
    }


def test_the_set_covers_every_exercise_with_several_mistakes():
    per = defaultdict(int)
    for t in MISTAKES:
        per[t.check] += 1
    assert set(per) == {ex.check for ex in checks.EXERCISES.values()}
    assert min(per.values()) >= 4, per


def test_every_typical_mistake_is_caught(outcomes):
    missed = [k for k, (_, o) in outcomes.items() if o == "missed"]
    assert not missed, missed


def test_no_hint_names_a_mistake_the_student_did_not_make(outcomes):
    wrong = [k for k, (_, o) in outcomes.items() if o == "wrong"]
    assert not wrong, wrong


def test_every_class_of_mistake_is_named(outcomes):
    named = defaultdict(list)
    for t, o in outcomes.values():
        named[t.kind].append(o == "named")
    unnamed = sorted(kind for kind, got in named.items() if not any(got))
    assert not unnamed, unnamed
    # and every single typical mistake of the fixed set (none is left to "caught, no name")
    assert [k for k, (_, o) in outcomes.items() if o != "named"] == []
