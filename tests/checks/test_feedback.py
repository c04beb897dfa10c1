"""What a check says about how the student's function behaves, and the box it shows."""

import numpy as np
import pytest

from labkit import checks
from labkit import kinematics as kin


def good_inverse(T):
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def test_a_right_answer_passes():
    assert checks.check_inverse_pose(good_inverse, raise_on_fail=False).passed


def test_forgotten_return_is_named():
    def inverse_pose(T):
        good_inverse(T)

    res = checks.check_inverse_pose(inverse_pose, raise_on_fail=False)
    assert res.status == "failed" and "returned None: did you forget `return`?" in res.message


def test_input_changed_in_place_fails_even_with_right_numbers():
    def inverse_pose(T):
        T[:] = good_inverse(T)
        return T

    res = checks.check_inverse_pose(inverse_pose, raise_on_fail=False)
    assert res.status == "failed" and res.cases_passed == res.cases
    assert any("changed its input T in place" in p for p in res.problems)


def test_a_list_where_an_array_is_asked_fails():
    res = checks.check_inverse_pose(lambda T: good_inverse(T).tolist(), raise_on_fail=False)
    assert res.status == "failed" and any("NumPy array" in p for p in res.problems)


inv = np.linalg.inv  # a forbidden function under another name


def _helper(T):
    return inv(T)


@pytest.mark.parametrize(
    "student",
    [lambda T: np.linalg.inv(T), lambda T: _helper(T), lambda T: np.linalg.pinv(T)],
    ids=["direct", "through a helper and an alias", "pinv"],
)
def test_forbidden_calls_are_found(student):
    res = checks.check_inverse_pose(student, raise_on_fail=False)
    assert res.status == "failed" and any("asks you not to use" in p for p in res.problems)


def test_the_kits_own_function_is_not_an_answer():
    res = checks.check_inverse_pose(kin.inverse_transform, raise_on_fail=False)
    assert res.status == "failed" and "the kit's own function" in res.message


def test_error_in_student_code_points_at_the_students_line():
    def inverse_pose(T):
        return T[:3, :3] @ T  # shapes (3, 3) @ (4, 4)

    res = checks.check_inverse_pose(inverse_pose, raise_on_fail=False)
    assert "ValueError" in res.message and "of inverse_pose: return T[:3, :3] @ T" in res.message


def test_box_shows_case_expected_got_hint_and_no_source():
    def inverse_pose(T):
        return np.transpose(T)

    res = checks.check_inverse_pose(inverse_pose, raise_on_fail=False)
    text, page = str(res), res._repr_html_()
    for part in ("[FAILED]", "case:", "expected:", "you gave:", "hint:"):
        assert part in text
    assert "Mistake(" not in text and "predict" not in text and "Traceback" not in text
    assert "<table" in page and "you gave" in page
    with pytest.raises(checks.ExerciseFailed) as info:
        checks.check_inverse_pose(inverse_pose, raise_on_fail=True)
    assert info.value._render_traceback_() == text.split("\n")


def test_a_mistake_must_explain_every_failing_case():
    from labkit.checks._core import Case, Mistake, run_check

    cases = [Case((x,), f"x = {x}") for x in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)]
    # the "mistake" explains the first five failing cases, not the last two
    m = Mistake("doubled", predict=lambda x: 2 * x if x < 6 else -x)
    res = run_check(
        "07.depth_error",
        lambda x: 2 * x + (x > 5),
        cases,
        lambda x: x,
        [m],
        raise_on_fail=False,
    )
    assert res.status == "failed" and res.hint is None, res


def test_check_exercise_runs_a_check_by_id():
    res = checks.check_exercise("01.inverse_pose", good_inverse)
    assert res.passed and res.exercise == "01.inverse_pose" and res.points == 1.0
    with pytest.raises(KeyError):
        checks.check_exercise("99.nothing", good_inverse)


class _FakeShell:
    execution_count = 1


@pytest.mark.parametrize("under_nbgrader", [False, True])
def test_in_a_notebook_a_failure_raises_only_under_nbgrader(monkeypatch, under_nbgrader):
    """Jupyter: the box is shown and Run All goes on; nbgrader's autograder fails a test cell
    only if it raises, so under nbgrader the check raises after its box."""
    from labkit.checks import _core

    monkeypatch.setattr(_core, "_ipython", lambda: _FakeShell())
    monkeypatch.delenv(_core.NBGRADER_ENV, raising=False)
    if under_nbgrader:
        monkeypatch.setenv(_core.NBGRADER_ENV, "autograde")

    def inverse_pose(T):
        return T

    if under_nbgrader:
        with pytest.raises(checks.ExerciseFailed):
            checks.check_inverse_pose(inverse_pose)
    else:
        assert checks.check_inverse_pose(inverse_pose).status == "failed"
