"""The experiment runner: resumable, worker-count independent, honest about faults."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labkit.errors import ConfigurationError
from labkit.experiment.config import ExperimentConfig, trial_seed
from labkit.experiment.runner import run_experiment
from labkit.experiment.store import load_trials

pytestmark = [pytest.mark.slow, pytest.mark.sim]

SMALL = dict(trials=6, seed=3, calibration_poses=10, template_views=2, table1_trials=0)


def _records(out):
    recs = sorted(load_trials(Path(out) / "trials.jsonl"), key=lambda r: r["trial"])
    for r in recs:
        r.pop("wall_time_s")
    return recs


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    summary = run_experiment(ExperimentConfig(**SMALL), out, workers=1, progress=False)
    return out, summary


def test_summary_fields_and_files(reference):
    out, s = reference
    for key in (
        "trials",
        "completed",
        "success_rate",
        "wilson_95",
        "mean_move_to_target_s",
        "mean_target_to_station_s",
        "failures",
        "errors",
        "recorded",
        "wall_s",
    ):
        assert key in s
    assert s["trials"] == s["recorded"] == 6 and s["errors"] == 0 and len(_records(out)) == 6
    for name in (
        "trials.jsonl",
        "summary.json",
        "report.md",
        "success.png",
        "times.png",
        "failures.png",
    ):
        assert (out / name).exists(), name
    assert "| paper (Du & Xu 2020) | 200 | 189 | 94.5%" in (out / "report.md").read_text()
    rec = _records(out)[0]
    for key in ("trial", "seed", "success", "failure", "move_to_target_s", "target_to_station_s"):
        assert key in rec


def test_two_workers_give_the_same_trials(reference, tmp_path):
    out, _ = reference
    run_experiment(ExperimentConfig(**SMALL), tmp_path, workers=2, progress=False)
    assert _records(tmp_path) == _records(out)


def test_resumes_after_a_kill_with_the_results_of_an_uninterrupted_run(reference, tmp_path):
    out_ref, _ = reference
    cmd = [
        sys.executable,
        "-m",
        "labkit.cli",
        "experiment",
        "--trials",
        "6",
        "--seed",
        "3",
        "--calibration-poses",
        "10",
        "--table1-trials",
        "0",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(tmp_path),
    ]
    # (template_views is not a CLI option: the CLI uses the default, 4, so the comparison below
    # does too)
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    trials = tmp_path / "trials.jsonl"
    deadline = time.time() + 300
    while time.time() < deadline and (not trials.exists() or trials.read_text().count("\n") < 2):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = trials.read_text().count("\n")
    assert 2 <= partial < 6, f"the run was not interrupted mid-way ({partial} trials)"
    with open(trials, "a") as fh:  # a torn last line, as a kill mid-write leaves
        fh.write('{"trial": 5, "seed": 1')
    cfg = ExperimentConfig(**{**SMALL, "template_views": 4})
    run_experiment(cfg, tmp_path, workers=1, progress=False)
    recs = _records(tmp_path)
    assert [r["trial"] for r in recs] == list(range(6))  # each trial once
    # and the same as an uninterrupted run of that configuration
    full = tmp_path.parent / (tmp_path.name + "_full")
    run_experiment(cfg, full, workers=1, progress=False)
    assert recs == _records(full)


def test_another_configuration_in_the_same_directory_is_refused(reference):
    out, _ = reference
    with pytest.raises(ConfigurationError, match="another configuration"):
        run_experiment(ExperimentConfig(**{**SMALL, "seed": 4}), out, workers=1, progress=False)


def test_a_camera_error_lowers_the_success_rate(reference, tmp_path):
    _, nominal = reference
    bad = run_experiment(
        ExperimentConfig(**{**SMALL, "faults": {"calib_deg": 8.0}}),
        tmp_path,
        workers=1,
        progress=False,
    )
    assert nominal["completed"] >= 5
    assert bad["completed"] <= nominal["completed"] - 3
    assert sum(bad["failures"].values()) == bad["trials"] - bad["completed"]


def test_bad_configuration():
    with pytest.raises(ConfigurationError):
        ExperimentConfig(trials=0)
    with pytest.raises(ConfigurationError):
        ExperimentConfig(faults={"calib_deg": -1.0})
    with pytest.raises(ConfigurationError, match="unknown fault"):
        ExperimentConfig(faults={"no_such_fault": 1.0})


@pytest.mark.parametrize(
    "make",
    [
        lambda: ExperimentConfig(seed=-1),
        lambda: trial_seed(-3, 0),
        lambda: trial_seed(0, 1.5),
        lambda: __import__("labkit.sim.greenhouse.layout", fromlist=["sample_scene"]).sample_scene(
            -1
        ),
    ],
)
def test_negative_or_fractional_seeds_are_refused_with_a_clear_error(make):
    with pytest.raises(ConfigurationError, match="non-negative integer"):
        make()


def test_cli_summary_when_no_pick_succeeded(monkeypatch, capsys):
    """With every pick failed the means are None: the tables say n/a instead of crashing."""
    from labkit.cli import main

    summary = dict(
        trials=2,
        completed=0,
        success_rate=0.0,
        wilson_95=[0.0, 0.66],
        failures={"grasp_missed": 2},
        mean_move_to_target_s=None,
        mean_target_to_station_s=None,
        wall_s=1.0,
        table1=[
            dict(
                calibration_poses=6,
                T_BC_error_mm=None,
                T_BC_error_deg=None,
                trials=2,
                completed=0,
                mean_move_to_target_s=None,
                mean_target_to_station_s=None,
            )
        ],
    )
    monkeypatch.setattr("labkit.experiment.runner.run_experiment", lambda *a, **k: summary)
    assert (
        main(
            [
                "experiment",
                "--trials",
                "2",
                "--table1-trials",
                "2",
                "--no-progress",
                "--out",
                "unused",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "0/2 picks completed" in out and "mean move to target n/a s" in out and "n/a mm" in out
