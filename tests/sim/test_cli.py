"""``labkit pick``'s options are checked before the simulator starts; a bug exits with 1."""

import argparse
import json
import subprocess
import sys

import pytest

from labkit.sim import cli
from labkit.sim.task import TrialResult, error_result


@pytest.mark.parametrize(
    "argv, says",
    [
        (["--seed", "-1"], "seed must be a non-negative integer"),
        (["--seed", "2.5"], "seed must be a non-negative integer"),
        (["--calibration-poses", "3"], "marker views >= 6"),
        (["--calibration-poses", "5000"], "MAX_CALIBRATION_POSES"),
        (["--record", "/proc/version/trial.npz"], "cannot write"),
        (["--record", "trial.txt"], "ending in .npz"),
        (["--scenario", "orchard"], "invalid choice"),
    ],
)
def test_a_bad_option_is_one_line_and_status_2_before_anything_starts(argv, says):
    r = subprocess.run(
        [sys.executable, "-m", "labkit", "pick", *argv], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("labkit pick: error:") and says in lines[0]
    assert "pybullet" not in r.stderr  # refused before PyBullet was even imported


def test_a_trial_that_hit_a_bug_exits_1_with_its_traceback(capsys):
    try:
        {}["red"]
    except KeyError as exc:
        res = error_result(3, None, exc)
    args = argparse.Namespace(json=True, record=None)
    assert cli._report(res, args, []) == 1
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["failure"] == "error" and data["detail"] == "KeyError: 'red'"
    assert "Traceback" in err and "KeyError: 'red'" in err
    ok = TrialResult(3, 3, True, None, 1.0, 1.0)
    assert cli._report(ok, argparse.Namespace(json=False, record=None), ["fine"]) == 0
    assert capsys.readouterr().out == "fine\n"
