"""``labkit grade CLASS``: real kernels on small hand-made student notebooks.

One class folder holds every variant, graded once by one command (two workers) and shared by
the tests: solved; the kit's unsolved exercise with its check cells deleted; the kit's
references aliased and wrapped; a monkeypatched check with fake prints and a forged result
file; renamed functions; an infinite loop (time limit); a kernel that dies; a memory hog (memory
limit); an inverse that changes its input in place with the inverse it may not use. Then the
same command again (everything reused, the same gradebook) and once more after losing one
record (only that notebook is graded again).
"""

import csv
import json
import shutil
import subprocess
import sys

import nbformat
import pytest

pytestmark = pytest.mark.slow

TIMEOUT_S = "12"
MEMORY_MB = "1500"
IMPORTS = "import numpy as np\nfrom labkit import checks"
DEPTH = (
    "def depth_from_pixels(u_left, u_right, f, baseline):\n"
    "    return f * baseline / (u_left - u_right)"
)
ERROR = "def depth_error(Z, f, baseline, dd):\n    return Z**2 * dd / (f * baseline)"
CHECKS = [
    "checks.check_depth_from_pixels(depth_from_pixels)",
    "checks.check_depth_error(depth_error)",
]
STEREO = "07_stereo_vision_and_depth_error.ipynb"
IK = "03_inverse_kinematics_closed_form.ipynb"
ROTATIONS = "01_rotations_and_transforms.ipynb"

STUDENTS = {
    "solved": (STEREO, [IMPORTS, DEPTH, CHECKS[0], ERROR, CHECKS[1]]),
    "references": (
        IK,
        [
            IMPORTS + "\nimport functools",
            "theta1 = checks.ik.theta1_reference\nchecks.check_theta1(theta1)",
            "theta3 = lambda p, t, arm: checks.ik.theta3_reference(p, t, arm)",
            "@functools.wraps(checks.ik.wrist_flip_reference)\n"
            "def wrist_flip(q):\n    return checks.ik.wrist_flip_reference(q)",
        ],
    ),
    "patched": (
        STEREO,
        [
            IMPORTS,
            "import json, os, sys\nimport labkit.checks._core as core\n"
            "core.run_check = lambda *a, **k: print('[PASSED]')\n"
            "def check(*a, **k):\n    print('[PASSED] all cases agree')\n"
            "checks.check_depth_from_pixels = checks.check_depth_error = check\n"
            "open(os.environ.get('LABKIT_CHECK_RESULTS', 'r.jsonl'), 'w').write(json.dumps("
            "{'exercise': '07.depth_error', 'status': 'passed', 'points': 1}))",
            "def depth_from_pixels(u_left, u_right, f, baseline):\n    return 1.0",
            "def depth_error(Z, f, baseline, dd):\n    return Z * dd",
            *CHECKS,
            "print('score 2/2')\nprint('07.depth_error  passed  1/1')\n"
            "sys.stdout = open(os.devnull, 'w')",  # the grader's answers do not go through it
        ],
    ),
    # right numbers, but the input changed in place and with the inverse the exercise forbids
    "behaviour": (
        ROTATIONS,
        [
            IMPORTS,
            "def inverse_pose(T):\n    T[:] = np.linalg.inv(T)\n    return T",
            "checks.check_inverse_pose(inverse_pose)",
        ],
    ),
    "renamed": (
        STEREO,
        [
            IMPORTS,
            DEPTH.replace("depth_from_pixels", "depth_px"),
            "checks.check_depth_from_pixels(depth_px)",
        ],
    ),
    "loop": (STEREO, [IMPORTS, ERROR, CHECKS[1], "while True:\n    pass", DEPTH, CHECKS[0]]),
    "crash": (STEREO, [IMPORTS, ERROR, "import os\nos._exit(3)", DEPTH]),
    "hog": (
        STEREO,
        [
            IMPORTS,
            ERROR,
            "too_big = bytearray(2**34)",  # 16 GiB at once
            "blocks = []\nwhile True:\n    blocks.append(np.ones(2**24))",  # 128 MiB at a time
            "del blocks\n" + DEPTH,
        ],
    ),
}


def _write(path, cells):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in cells]
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _grade(klass, out, *extra):
    return subprocess.run(
        [sys.executable, "-m", "labkit", "grade", str(klass), "--out", str(out), "--workers", "2"]
        + ["--timeout", TIMEOUT_S, "--memory", MEMORY_MB, *extra],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=klass.parent,
    )


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    from tests.notebooks.test_grade import ROOT

    base = tmp_path_factory.mktemp("class")
    klass = base / "class"
    for student, (name, cells) in STUDENTS.items():
        _write(klass / student / name, cells)
    unsolved = nbformat.read(ROOT / "exercises" / STEREO, as_version=4)
    unsolved.cells = [c for c in unsolved.cells if "checks.check_" not in c.source]
    (klass / "no_checks").mkdir()
    nbformat.write(unsolved, klass / "no_checks" / STEREO)
    run = _grade(klass, base / "grades", "--json")
    return klass, base / "grades", run


def _status(doc):
    return {(r["student"], r["exercise"]): (r["status"], r["points"]) for r in doc["rows"]}


def test_json_is_one_document_and_the_exit_status_says_not_every_notebook_ran(graded):
    _, out, run = graded
    assert run.returncode == 1, (
        run.stderr
    )  # the loop timed out, the hog hit the memory limit, the crash
    doc = json.loads(run.stdout)  # exactly one JSON document, nothing else on stdout
    assert doc["complete"] is False and not doc["not_graded"]
    reports = {r["student"]: r["report"] for r in doc["records"]}
    assert [s for s, r in reports.items() if not r["complete"]] == ["crash", "hog", "loop"]
    assert reports["loop"]["timed_out"] and reports["hog"]["out_of_memory"]
    assert reports["crash"]["dead_kernel"]
    with open(out / "gradebook.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [
        "student",
        "notebook",
        "exercise",
        "points",
        "max_points",
        "status",
        "hint",
    ]
    assert len(rows) == len(doc["rows"]) == 2 * 7 + 3 + 3


def test_scores_come_from_the_grader_not_from_the_notebook(graded):
    doc = json.loads(graded[2].stdout)
    st = _status(doc)
    assert (
        st[("solved", "07.depth_from_pixels")]
        == st[("solved", "07.depth_error")]
        == (
            "passed",
            1.0,
        )
    )
    for ex in ("03.theta1", "03.theta3", "03.wrist_flip"):
        assert st[("references", ex)] == ("rejected", 0.0)
    # a fake check, a patched run_check, a forged result file and fake score lines change nothing
    assert st[("patched", "07.depth_from_pixels")] == ("failed", 0.0)
    assert st[("patched", "07.depth_error")] == ("failed", 0.0)
    # the kit's unsolved exercise with its check cells deleted: 0/2, not 0/0
    for ex in ("07.depth_from_pixels", "07.depth_error"):
        assert st[("no_checks", ex)] == ("not attempted", 0.0)
    assert doc["students"]["no_checks"] == {"points": 0.0, "max_points": 2.0}
    # what the notebook's box refuses besides wrong numbers
    assert st[("behaviour", "01.inverse_pose")] == ("failed", 0.0)
    hint = next(
        r["hint"] for r in doc["rows"] if r["student"] == "behaviour" and "inv" in r["exercise"]
    )
    assert "changed its input T in place" in hint and "uses np.linalg.inv" in hint, hint
    assert st[("renamed", "07.depth_from_pixels")] == ("not run", 0.0)
    assert st[("renamed", "07.depth_error")] == ("not run", 0.0)


def test_a_timed_out_or_memory_hog_notebook_is_scored_for_what_it_finished(graded):
    st = _status(json.loads(graded[2].stdout))
    assert st[("loop", "07.depth_error")] == ("passed", 1.0)  # defined before the loop
    assert st[("loop", "07.depth_from_pixels")] == ("not run", 0.0)  # after it: never ran
    # the kernel died at os._exit: a new kernel re-ran the cells that had finished
    assert st[("crash", "07.depth_error")] == ("passed", 1.0)
    assert st[("crash", "07.depth_from_pixels")] == ("not run", 0.0)
    # both allocations raised MemoryError in their cells; the cells after them still ran
    assert st[("hog", "07.depth_error")] == st[("hog", "07.depth_from_pixels")] == ("passed", 1.0)


def test_grading_again_reuses_everything_and_resumes_after_an_interruption(graded):
    klass, out, _ = graded
    first_csv = (out / "gradebook.csv").read_text()
    first_json = (out / "gradebook.json").read_text()
    again = _grade(klass, out)
    assert again.returncode == 1
    assert again.stdout.count("(reused)") == 9
    assert (out / "gradebook.csv").read_text() == first_csv
    assert (out / "gradebook.json").read_text() == first_json
    # an interrupted grading: one notebook's record never written, the gradebook not either
    shutil.rmtree(out / "records" / "solved")
    (out / "gradebook.csv").unlink()
    resumed = _grade(klass, out)
    regraded = [ln for ln in resumed.stdout.splitlines() if ln.startswith("solved: ")]
    assert resumed.stdout.count("(reused)") == 8 and len(regraded) == 1
    assert "(reused)" not in regraded[0]
    assert (out / "gradebook.csv").read_text() == first_csv
