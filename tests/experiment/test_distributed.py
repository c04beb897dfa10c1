"""The experiment on Dask: a scheduler and two workers as separate processes give the local
run's records and summary, and a worker killed mid-run loses nothing."""

import json
import subprocess
import sys
from functools import partial
from pathlib import Path

import pytest

from labkit.executor import Where
from labkit.experiment.config import ExperimentConfig
from labkit.experiment.runner import run_experiment
from labkit.experiment.store import load_trials
from tests.executor.processes import dask_processes
from tests.experiment.killing_rig import killing_bench_rig

pytestmark = [pytest.mark.slow, pytest.mark.sim]

SMALL = dict(trials=8, seed=5, calibration_poses=10, table1_trials=0)
CLI = ["--trials", "8", "--seed", "5", "--calibration-poses", "10", "--table1-trials", "0"]


def records(out) -> dict:
    """trial -> record, without the wall time (the one field that depends on the machine)."""
    recs = load_trials(Path(out) / "trials.jsonl")
    return {r["trial"]: {k: v for k, v in r.items() if k != "wall_time_s"} for r in recs}


def summary(out) -> dict:
    s = json.loads((Path(out) / "summary.json").read_text())
    s.pop("wall_s")
    return s


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    run_experiment(ExperimentConfig(**SMALL), out, workers=1, progress=False)
    return out


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    with dask_processes(tmp_path_factory.mktemp("dask"), workers=2) as address:
        yield address


def test_the_scheduler_gives_the_local_run(reference, scheduler, tmp_path):
    out = tmp_path / "dask"
    cmd = [sys.executable, "-m", "labkit", "experiment", *CLI, "--scheduler", scheduler]
    r = subprocess.run([*cmd, "--out", str(out), "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"dask: 2 workers at {scheduler}" in r.stderr
    assert records(out) == records(reference) and len(records(out)) == 8
    assert summary(out) == summary(reference)


def test_a_killed_worker_loses_nothing(reference, scheduler, tmp_path):
    """Trial 2 kills its worker once (it runs again elsewhere and gives its own result); trial
    5 kills every worker that runs it (recorded as an error after two); the others go on."""
    out = tmp_path / "killed"
    factory = partial(killing_bench_rig, always={5}, once={2}, marks=str(tmp_path))
    s = run_experiment(
        ExperimentConfig(**SMALL),
        out,
        progress=False,
        rig_factory=factory,
        where=Where(scheduler=scheduler),
    )
    assert (tmp_path / "killed-2").exists()
    got, want = records(out), records(reference)
    dead = got.pop(5)
    assert dead["failure"] == "error" and "killed the 2 Dask workers" in dead["detail"]
    assert dead["traceback"] and s["errors"] == 1 and s["recorded"] == 8
    del want[5]
    assert got == want
