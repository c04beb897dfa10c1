"""Every rig's temporary directory (``labkit-rig-*``) is gone when a run ends, however it ends.

Each test gives the run a temporary directory of its own (``TMPDIR``), so rigs that other tests
or programs make at the same time do not count.
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from labkit.experiment.config import ExperimentConfig
from labkit.experiment.runner import run_experiment

pytestmark = [pytest.mark.slow, pytest.mark.sim]

TINY = dict(trials=2, seed=1, calibration_poses=8, template_views=1, table1_trials=0)


def rig_dirs(tmp) -> list[str]:
    return sorted(p.name for p in tmp.glob("labkit-rig-*"))


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))  # for the workers
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))  # for this process
    return tmp


@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_leaves_no_rig_directories(tmp_path, private_tmp, workers):
    s = run_experiment(ExperimentConfig(**TINY), tmp_path / "run", workers=workers, progress=False)
    assert s["recorded"] == 2
    assert rig_dirs(private_tmp) == []


def test_ctrl_c_leaves_no_rig_directories(tmp_path, private_tmp):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "labkit.cli", "experiment", "--trials", "40", "--seed", "1"]
    cmd += ["--calibration-poses", "8", "--table1-trials", "0", "--workers", "2"]
    cmd += ["--no-progress", "--out", str(out)]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    trials = out / "trials.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if trials.exists() and trials.read_bytes().count(b"\n") >= 1:
            break
        time.sleep(0.1)
    assert rig_dirs(private_tmp), "the rigs were not running when Ctrl-C came"
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: to the whole process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted: finished trials are kept" in err
    assert "Traceback" not in err  # the workers did not die on the signal
    assert rig_dirs(private_tmp) == []
    assert 1 <= trials.read_bytes().count(b"\n") < 40
