"""The grader's parts that need no kernel: the kit's exercise list, the replay of a check on
answers sent back as JSON, the rejection of the kit's own functions, nbgrader metadata, bad input.

Every exercise's kit solution is served through the probe's own encoding (as the kernel would
send it) and must pass; the stubs must be "not attempted"; the kit's references, aliased or
wrapped, must be rejected.
"""

import base64
import copy
import functools
import json
import pickle
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from labkit import checks
from labkit.checks import EXERCISES
from labkit.cli import main
from labkit.errors import ConfigurationError
from labkit.notebooks import _probe, grade
from labkit.notebooks.grade import (
    NOT_RUN,
    REJECTED,
    _decode,
    _score_exercise,
    kit_notebooks,
    notebook_key,
    read_notebook,
)

ROOT = Path(__file__).resolve().parents[2]
CHECK_DIRS = (str(ROOT / "labkit" / "checks"),)


def _ask_from(ns):
    """What the kernel would answer, for the functions of namespace ``ns`` (JSON round trip)."""

    def ask(function, calls, forbidden=()):
        req = {"function": function, "calls": calls, "forbidden": list(forbidden)}
        request = base64.b64encode(pickle.dumps(req))
        return json.loads(json.dumps(_probe._answer(ns, request, CHECK_DIRS)))

    return ask


def _namespace(path, function):
    """The import cell and the cell defining ``function`` of a kit notebook, run."""
    nb = nbformat.read(path, as_version=4)
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    definer = next(s for s in code if re.search(rf"^def {function}\(", s, re.M))
    ns = {}
    exec(compile(code[0], f"{path.name}:imports", "exec"), ns)
    exec(compile(definer, f"{path.name}:{function}", "exec"), ns)
    return ns


KIT = kit_notebooks()
ALL = [(nb, ex_id, fn) for nb in KIT.values() for ex_id, fn in nb.exercises]


def test_the_kit_lists_every_exercise_once():
    listed = [ex_id for _, ex_id, _ in ALL]
    assert sorted(listed) == sorted(EXERCISES) and len(set(listed)) == len(listed)
    assert KIT["03"].exercises == (
        ("03.theta1", "theta1"),
        ("03.theta3", "theta3"),
        ("03.wrist_flip", "wrist_flip"),
    )
    assert notebook_key("03_x.ipynb") == "03" and notebook_key("04b_own_arm.ipynb") == "04b"
    assert notebook_key("alice.ipynb") is None


@pytest.mark.parametrize("nb, ex_id, fn", ALL, ids=[a[1] for a in ALL])
def test_kit_solutions_pass_and_stubs_are_not_attempted_through_the_probe(nb, ex_id, fn):
    ex = EXERCISES[ex_id]
    solved = _score_exercise(ex, fn, _ask_from(_namespace(ROOT / "notebooks" / nb.name, fn)), None)
    assert (solved["status"], solved["points"]) == ("passed", ex.points), solved["message"]
    stub = _score_exercise(ex, fn, _ask_from(_namespace(ROOT / "exercises" / nb.name, fn)), None)
    assert (stub["status"], stub["points"]) == ("not attempted", 0.0)


def _wrapped(ref):
    @functools.wraps(ref)
    def student(*args):
        return ref(*args)

    return student


@pytest.mark.parametrize(
    "make",
    [
        lambda ref: ref,  # theta1 = checks.ik.theta1_reference
        lambda ref: functools.partial(ref),
        lambda ref: lambda *args: ref(*args),  # a wrapper: runs check code while it answers
        _wrapped,
    ],
    ids=["alias", "partial", "lambda", "wraps"],
)
def test_the_kits_reference_does_not_score(make):
    res = _score_exercise(
        EXERCISES["03.theta1"],
        "theta1",
        _ask_from({"theta1": make(checks.ik.theta1_reference)}),
        None,
    )
    assert res["status"] == REJECTED and res["points"] == 0.0
    assert "not your own code" in res["message"]


def test_any_of_the_kits_own_functions_does_not_score():
    # the kit's FK aliased as the answer to the FK exercise: its code lives in labkit/kinematics
    from labkit.kinematics import SEED_ARM

    res = _score_exercise(EXERCISES["02.fk_seed_arm"], "fk", _ask_from({"fk": SEED_ARM.fk}), None)
    assert res["status"] == REJECTED and "labkit.kinematics" in res["message"]


def test_a_kit_function_passed_as_an_argument_is_not_the_students_use_of_check_code():
    # central_difference(f, x, h) gets the check's own f; calling it is not cheating
    def central_difference(f, x, h):
        x = np.asarray(x, float)
        cols = [(np.ravel(f(x + h * e)) - np.ravel(f(x - h * e))) / (2 * h) for e in np.eye(x.size)]
        return np.stack(cols, axis=1)

    ask = _ask_from({"central_difference": central_difference})
    res = _score_exercise(EXERCISES["04.central_difference"], "central_difference", ask, None)
    assert res["status"] == "passed", res["message"]


def test_a_missing_or_wrong_kind_of_function():
    ex = EXERCISES["07.depth_error"]
    assert _score_exercise(ex, "depth_error", _ask_from({}), None)["status"] == NOT_RUN
    res = _score_exercise(ex, "depth_error", _ask_from({"depth_error": 3}), None)
    assert res["status"] == "failed" and "is a int, not a function" in res["message"]
    timed_out = _score_exercise(ex, "depth_error", lambda *request: None, None)
    assert timed_out["status"] == "timed out" and timed_out["points"] == 0


# what the notebook's box refuses besides wrong numbers: the grader must refuse it too
BEHAVIOUR = {
    "in place": (
        "01.inverse_pose",
        "inverse_pose",
        "def inverse_pose(T):\n"
        "    R, p = T[:3, :3].copy(), T[:3, 3].copy()\n"
        "    T[:3, :3] = R.T\n"
        "    T[:3, 3] = -R.T @ p\n"
        "    return T\n",
        "changed its input T in place",
    ),
    "np.linalg.inv": (
        "01.inverse_pose",
        "inverse_pose",
        "def inverse_pose(T):\n    return np.linalg.inv(T)\n",
        "uses np.linalg.inv, which this exercise asks you not to use",
    ),
    "inv through a helper": (
        "01.inverse_pose",
        "inverse_pose",
        "from numpy import linalg\n"
        "def _inv(M):\n    return linalg.inv(M)\n"
        "def inverse_pose(T):\n    return _inv(np.asarray(T, float))\n",
        "uses np.linalg.inv",
    ),
    "cv2.moments": (
        "05.centroid",
        "centroid",
        "import cv2\n"
        "def centroid(f):\n"
        "    m = cv2.moments(np.asarray(f, dtype=np.float64))\n"
        "    return np.array([m['m10'] / m['m00'], m['m01'] / m['m00']])\n",
        "uses cv2.moments",
    ),
    "a list": (
        "01.rot_z",
        "rot_z",
        "def rot_z(theta):\n"
        "    c, s = np.cos(theta), np.sin(theta)\n"
        "    return [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
        "this exercise asks for a NumPy array",
    ),
    "no return": (
        "01.rot_z",
        "rot_z",
        "def rot_z(theta):\n    c, s = np.cos(theta), np.sin(theta)\n",
        "returned None: did you forget `return`?",
    ),
}


@pytest.mark.parametrize("case", list(BEHAVIOUR), ids=list(BEHAVIOUR))
def test_the_grader_refuses_what_the_box_refuses(case):
    ex_id, fn, source, words = BEHAVIOUR[case]
    if "cv2" in source:
        pytest.importorskip("cv2")
    ns = {"np": np}
    exec(compile(source, f"<student {case}>", "exec"), ns)
    box = checks.check_exercise(ex_id, ns[fn])  # in the notebook: the student's own process
    res = _score_exercise(EXERCISES[ex_id], fn, _ask_from(ns), None)
    assert (res["status"], res["points"]) == ("failed", 0.0), res
    shown = " ".join([res["message"], *res["problems"]])
    assert words in shown, shown
    # the same verdict and the same words as the box
    assert (res["message"], res["problems"]) == (box.message, box.problems)
    assert res["hint"] == box.hint and box.status == "failed"


def test_the_probe_reports_in_place_changes_and_forbidden_uses():
    def student(T, scale):
        T *= scale
        return np.linalg.inv(T)

    request = base64.b64encode(
        pickle.dumps(
            {
                "function": "f",
                "calls": [(np.eye(4), 2.0), (np.eye(4), 1.0)],
                "forbidden": ["numpy.linalg.inv", "numpy.linalg.pinv", "no_such_module.f"],
            }
        )
    )
    answer = _probe._answer({"f": student}, request, CHECK_DIRS)
    assert [r["mutated"] for r in answer["results"]] == [[0], []]  # times 1: not changed
    assert answer["forbidden_used"] == ["numpy.linalg.inv"]
    assert answer["params"] == ["T", "scale"]
    assert grade._dotted_name(np.linalg.inv) == "numpy.linalg.inv"


@pytest.mark.parametrize("ex_id", sorted(EXERCISES))
def test_every_forbidden_object_is_found_again_by_its_dotted_name(ex_id):
    checks.check_exercise(ex_id, lambda *args: None)  # the check records what it forbids
    for name, obj in checks._core.forbidden_for(ex_id):
        found = _probe._resolve(grade._dotted_name(obj))
        assert found is obj or getattr(found, "__func__", None) is obj, (name, obj)


def test_a_kernel_naming_what_it_was_not_asked_about_changes_nothing():
    def inverse_pose(T):
        return np.linalg.inv(T)

    honest = _ask_from({"inverse_pose": inverse_pose})

    def ask(function, calls, forbidden=()):
        answer = honest(function, calls, ())
        answer["forbidden_used"] = ["builtins.len", 3, ["numpy.linalg.inv"], None]
        return answer

    res = _score_exercise(EXERCISES["01.inverse_pose"], "inverse_pose", ask, None)
    assert res["status"] == "passed" and not res["problems"], res


def test_the_replay_changes_what_the_kernel_changed():
    for arg in (np.eye(3), np.arange(4), np.zeros(2, bool), [1, 2], {"a": 1}, ([1.0], 2)):
        before = copy.deepcopy(arg)
        assert grade._spoil(arg) and checks._core._changed(before, arg), arg
    assert not grade._spoil(3.0) and not grade._spoil(np.empty(0))


def test_answers_are_decoded_as_data_never_unpickled():
    assert _decode({"t": "array", "dtype": "<f8", "shape": [2], "v": [1.0, "nan"]}).tolist()[0] == 1
    assert np.isnan(_decode({"t": "array", "dtype": "<f8", "shape": [2], "v": [1.0, "nan"]})[1])
    obj = _decode({"t": "array", "dtype": "|O", "shape": [1], "v": ["x"]})  # object arrays: no
    assert "undecodable" in repr(obj)
    frame = _decode({"t": "object", "type": "DataFrame", "repr": "   a\n0  1"})
    assert type(frame).__name__ == "DataFrame" and repr(frame) == "   a\n0  1"
    assert _decode({"t": "tuple", "v": [{"t": "int", "v": 1}, {"t": "none"}]}) == (1, None)
    assert _decode("not a dict") is not None  # whatever comes, no exception


def test_probe_encodes_what_students_return():
    enc = json.loads(json.dumps(_probe._encode([np.int64(3), (1.5, None), {"a": np.eye(2)}])))
    assert _decode(enc)[0] == 3 and _decode(enc)[1] == (1.5, None)
    assert np.array_equal(_decode(enc)[2]["a"], np.eye(2))


def test_nbgrader_metadata_on_the_exercises():
    """The shape nbgrader's schema version 3 asks of a cell (nbgrader.nbgraderformat.v3)."""
    for nb in KIT.values():
        ex_nb = nbformat.read(ROOT / "exercises" / nb.name, as_version=4)
        marked = [c for c in ex_nb.cells if "nbgrader" in c.metadata]
        ids = [c.metadata.nbgrader["grade_id"] for c in marked]
        assert len(ids) == len(set(ids)), nb.name
        tests = {}
        for c in marked:
            m = c.metadata.nbgrader
            assert m["schema_version"] == 3 and c.cell_type == "code"
            assert re.fullmatch(r"[a-zA-Z0-9_\-]+", m["grade_id"]), m["grade_id"]
            assert {type(m[k]) for k in ("grade", "solution", "locked")} == {bool}
            if m["solution"]:
                assert not m["grade"] and not m["locked"] and "YOUR CODE HERE" in c.source
            else:
                assert m["grade"] and m["locked"] and "check_" in c.source
                tests[m["grade_id"]] = m["points"]
        assert tests == {ex.replace(".", "-"): EXERCISES[ex].points for ex, _ in nb.exercises}


def test_unknown_notebook_name(tmp_path):
    nb = tmp_path / "alice.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), nb)
    with pytest.raises(ConfigurationError, match=r"unknown notebook: the file name 'alice.ipynb'"):
        grade.grade_notebook(nb, timeout=5)
    with pytest.raises(ConfigurationError, match="unknown notebook: notebook '99'"):
        grade.grade_notebook(nb, timeout=5, notebook="99")
    (tmp_path / "03_x.ipynb").write_text('{"nbformat": 4, "cells": "no"}')
    with pytest.raises(ConfigurationError, match="not a notebook"):
        read_notebook(tmp_path / "03_x.ipynb")


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    (tmp_path / "class" / "bob").mkdir(parents=True)
    (tmp_path / "class" / "bob" / "07_x.ipynb").write_text("{ not json")
    (tmp_path / "notes.txt").write_text("hello")
    (tmp_path / "03_empty.ipynb").write_text("")
    nbformat.write(nbformat.v4.new_notebook(), tmp_path / "alice.ipynb")
    cases = {
        "missing": ([str(tmp_path / "nope")], "no such file: "),
        "not a notebook": ([str(tmp_path / "notes.txt")], "is not valid JSON"),
        "empty": ([str(tmp_path / "03_empty.ipynb")], "is empty"),
        "damaged": ([str(tmp_path / "class")], "bob: not a notebook:"),
        "unknown name": ([str(tmp_path / "alice.ipynb")], "unknown notebook"),
        "top-level file": ([str(tmp_path)], "say which kit notebook"),
        "bad --notebook": (
            [str(tmp_path / "alice.ipynb"), "--notebook", "77"],
            "argument --notebook",
        ),
    }
    for what, (argv, words) in cases.items():
        status = main(["grade", *argv, "--out", str(tmp_path / "g")])
        err = capsys.readouterr().err
        assert status == 2, (what, err)
        lines = err.splitlines()
        assert len(lines) == 1 and words in lines[0] and "Traceback" not in err, (what, lines)


def test_an_arm_is_sent_as_its_table_and_rebuilt_by_the_grader():
    from labkit.kinematics import SerialArm, models

    arm = models.get("irb120")
    back = _decode(json.loads(json.dumps(_probe._encode(arm))))
    assert isinstance(back, SerialArm) and back.to_dict() == arm.to_dict()
    q = arm.random_joints(3, seed=1)
    assert np.allclose(back.fk(q), arm.fk(q))
    bad = {"t": "serial_arm", "v": {"t": "dict", "v": [[{"t": "str", "v": "rows"}, {"t": "none"}]]}}
    assert "undecodable" in repr(_decode(bad))  # a broken table is an opaque answer, not a crash
