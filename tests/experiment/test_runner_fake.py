"""The runner over fake rigs (no simulation): trials that raise, resuming over damaged records,
honest counts, retries after a failed set-up."""

import json
from pathlib import Path

import pytest

from labkit.cli import main
from labkit.errors import ConfigurationError
from labkit.experiment import run
from labkit.experiment.config import ExperimentConfig, trial_seed
from labkit.experiment.runner import run_experiment
from labkit.experiment.store import load_trials
from tests.experiment.fake_rig import FakeRigBug, fake_rig, result_for

N = 12
SMALL = dict(trials=N, seed=2, calibration_poses=10, template_views=2, table1_trials=0)


def go(out, workers=1, **kw):
    cfg = ExperimentConfig(**{**SMALL, **kw})
    return run_experiment(cfg, out, workers=workers, progress=False, rig_factory=fake_rig)


def records(out) -> list[dict]:
    return [json.loads(s) for s in (Path(out) / "trials.jsonl").read_text().splitlines()]


def ran(log: Path) -> list[int]:
    return [int(s) for s in log.read_text().split()] if log.exists() else []


@pytest.fixture
def log(tmp_path, monkeypatch):
    path = tmp_path / "ran.log"
    monkeypatch.setenv("FAKE_RIG_LOG", str(path))
    return path


def expected(i: int, seed: int = SMALL["seed"]) -> dict:
    r = result_for(i, trial_seed(seed, i), SMALL["calibration_poses"])
    r.pop("states")
    r.setdefault("traceback", None)  # a TrialResult's record always has the key
    return r


# -- trials that raise -----------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_a_trial_that_raises_is_recorded_with_its_traceback(tmp_path, monkeypatch, workers):
    monkeypatch.setenv("FAKE_RIG_RAISE_ON", "4")
    s = go(tmp_path / "run", workers=workers)
    recs = {r["trial"]: r for r in records(tmp_path / "run")}
    assert sorted(recs) == list(range(N))  # the other trials ran and are recorded
    for i in set(range(N)) - {4}:
        assert recs[i] == expected(i)
    err = recs[4]
    assert err["failure"] == "error" and err["success"] is False
    assert err["detail"] == "FakeRigBug: fake bug in trial 4"
    assert "Traceback (most recent call last)" in err["traceback"]
    assert "raise FakeRigBug" in err["traceback"] and "fake_rig.py" in err["traceback"]
    # not a pick: out of the denominator, not a failure
    ok = sum(expected(i)["success"] for i in range(N) if i != 4)
    assert (s["trials"], s["completed"], s["errors"], s["recorded"]) == (N - 1, ok, 1, N)
    assert s["success_rate"] == ok / (N - 1)
    assert "error" not in s["failures"] and sum(s["failures"].values()) == N - 1 - ok
    assert [f["trial"] for f in s["failed_trials"]] == [
        i for i in range(N) if i != 4 and not expected(i)["success"]
    ]
    assert s["error_trials"] == [dict(trial=4, seed=err["seed"], detail=err["detail"])]
    report = (tmp_path / "run" / "report.md").read_text()
    assert "1 trial raised errors (kit bugs, not counted as picks): see trials.jsonl" in report
    assert f"| labkit | {N - 1} | {ok} |" in report


def test_an_error_result_from_the_rig_is_recorded_as_it_came(tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_RIG_ERROR_RESULT_ON", "1,2")
    s = go(tmp_path)
    recs = {r["trial"]: r for r in records(tmp_path)}
    assert recs[1]["traceback"].endswith("ZeroDivisionError\n")
    assert (s["errors"], s["trials"]) == (2, N - 2)


@pytest.mark.slow
def test_trials_that_raised_run_once_more_on_the_next_run(tmp_path, monkeypatch, log):
    monkeypatch.setenv("FAKE_RIG_RAISE_ON", "3,7")
    go(tmp_path)
    assert sorted(ran(log)) == list(range(N))
    go(tmp_path)  # the bug is still there: they run again, once, and still raise
    assert sorted(ran(log)) == sorted([*range(N), 3, 7])
    assert sorted(r["trial"] for r in records(tmp_path)) == list(range(N))
    monkeypatch.delenv("FAKE_RIG_RAISE_ON")  # the bug fixed
    s = go(tmp_path)
    assert sorted(ran(log)) == sorted([*range(N), 3, 7, 3, 7])
    assert sorted(records(tmp_path), key=lambda r: r["trial"]) == [expected(i) for i in range(N)]
    assert (s["errors"], s["trials"]) == (0, N)
    aside = [json.loads(s) for s in (tmp_path / "trials.rejected.jsonl").read_text().splitlines()]
    assert [json.loads(e["raw"])["trial"] for e in aside] == [3, 7, 3, 7]
    assert all("superseded" in e["reason"] for e in aside)
    go(tmp_path)
    assert len(ran(log)) == N + 4  # nothing left to run


@pytest.mark.slow
def test_the_cli_finishes_the_other_trials_and_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_RIG_RAISE_ON", "0,5,9")
    monkeypatch.setattr("labkit.experiment.runner.bench_rig", fake_rig)
    out = tmp_path / "run"
    argv = ["experiment", "--trials", str(N), "--seed", "2", "--calibration-poses", "10"]
    argv += ["--table1-trials", "0", "--workers", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 1
    text = capsys.readouterr().out
    assert f"3 trials raised errors (kit bugs, not counted as picks): see {out}/trials.jsonl" in (
        text
    )
    assert f"/{N - 3} picks completed" in text
    assert len(records(out)) == N
    assert main(argv + ["--json"]) == 1
    monkeypatch.delenv("FAKE_RIG_RAISE_ON")
    assert main(argv) == 0
    assert "raised" not in capsys.readouterr().out


def test_every_trial_raising_gives_a_report_not_a_crash(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FAKE_RIG_RAISE_ON", ",".join(map(str, range(N))))
    s = go(tmp_path)
    assert (s["trials"], s["errors"], s["success_rate"], s["wilson_95"]) == (0, N, None, None)
    assert "| labkit | 0 | 0 | n/a | n/a |" in (tmp_path / "report.md").read_text()


def test_a_failed_set_up_leaves_no_configuration_behind(tmp_path, monkeypatch, log):
    monkeypatch.setenv("FAKE_RIG_SETUP_RAISES", "1")
    with pytest.raises(FakeRigBug, match="cannot calibrate"):
        go(tmp_path)
    assert not (tmp_path / "config.json").exists() and not ran(log)
    monkeypatch.delenv("FAKE_RIG_SETUP_RAISES")
    s = go(tmp_path, closed_loop=True, seed=9)  # a retry with other options is not refused
    assert s["recorded"] == N and s["config"]["seed"] == 9


# -- resuming --------------------------------------------------------------------------------------
@pytest.mark.slow
def test_only_the_damaged_trial_runs_again(tmp_path, log, capsys):
    ref = tmp_path / "ref"
    go(ref)
    out = tmp_path / "run"
    go(out)
    lines = (out / "trials.jsonl").read_bytes().split(b"\n")
    victim = json.loads(lines[5])["trial"]
    lines[5] = lines[5][: len(lines[5]) // 2]  # a torn line in the middle
    (out / "trials.jsonl").write_bytes(b"\n".join(lines))
    before = len(ran(log))
    s = go(out)
    assert ran(log)[before:] == [victim]
    err = capsys.readouterr().err
    assert "trials.jsonl line 6: not JSON" in err and f"trial {victim} runs again" in err
    assert sorted(records(out), key=lambda r: r["trial"]) == sorted(
        records(ref), key=lambda r: r["trial"]
    )
    assert json.loads((out / "summary.json").read_text()) == {**s, "wall_s": s["wall_s"]}


def test_only_trials_of_this_run_are_counted(tmp_path, log, capsys):
    cfg = ExperimentConfig(**SMALL)
    tmp_path.joinpath("config.json").write_text(json.dumps(cfg.to_json()))
    stray = [
        {**expected(2), "trial": N},  # from a longer run
        {**expected(2), "trial": -1},
        {**expected(3), "seed": 77},  # from another seed
        expected(4),
        {**expected(4), "wall_time_s": 2.0},  # a duplicate
    ]
    tmp_path.joinpath("trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in stray))
    s = go(tmp_path)
    assert sorted(ran(log)) == [i for i in range(N) if i != 4]
    assert s["trials"] + s["errors"] == s["recorded"] == N
    assert [r["trial"] for r in load_trials(tmp_path / "trials.jsonl", N, SMALL["seed"])] == list(
        range(N)
    )
    assert len(records(tmp_path)) == N
    assert capsys.readouterr().err.count("warning:") == 4


@pytest.mark.slow
def test_damaged_side_files_are_rebuilt(tmp_path, log, capsys):
    s0 = go(tmp_path)
    setups = json.loads((tmp_path / "setups.json").read_text())
    (tmp_path / "setups.json").write_bytes(b"\0" * 64)
    (tmp_path / "summary.json").write_bytes(b'{"trials": 1')
    s = go(tmp_path)
    assert len(ran(log)) == N  # no trial ran again: only the set-up was computed
    assert "setups.json cannot be read" in capsys.readouterr().err
    assert json.loads((tmp_path / "setups.json").read_text()) == setups
    assert json.loads((tmp_path / "summary.json").read_text()) == s
    assert {**s, "wall_s": 0} == {**s0, "wall_s": 0}


@pytest.mark.slow
def test_table1_groups_are_their_own_files(tmp_path, log):
    s = go(tmp_path, table1_trials=3, table1_budgets=(6, 10))
    assert len(records(tmp_path)) == N
    t1 = load_trials(tmp_path / "table1" / "poses_06.jsonl", 3, SMALL["seed"])
    assert [r["trial"] for r in t1] == [0, 1, 2]
    assert [(row["calibration_poses"], row["trials"]) for row in s["table1"]] == [(6, 3), (10, 3)]
    assert s["table1"][0]["T_BC_error_mm"] == pytest.approx(10 / 6)


@pytest.mark.slow
def test_run_returns_the_records_it_wrote(tmp_path, monkeypatch):
    monkeypatch.setattr("labkit.experiment.runner.bench_rig", fake_rig)
    summary, recs = run(trials=4, seed=2, out=tmp_path, calibration_poses=10, template_views=2)
    assert recs == [expected(i) for i in range(4)] and summary["recorded"] == 4


# -- where the trials run ----------------------------------------------------------------------
@pytest.mark.slow
def test_a_local_cluster_gives_the_pools_records_and_the_trials_that_raised(tmp_path, monkeypatch):
    """A Dask LocalCluster of one worker (a process of its own) records what this process
    records, the trial that raised included, with Table 1's groups."""
    from labkit.executor import Executor, Where

    monkeypatch.setenv("FAKE_RIG_RAISE_ON", "3")
    here = go(tmp_path / "here", table1_trials=2)
    cfg = ExperimentConfig(**{**SMALL, "table1_trials": 2})
    with Executor(Where(cluster=1), say=lambda line: None) as ex:
        there = run_experiment(
            cfg, tmp_path / "there", progress=False, rig_factory=fake_rig, where=ex
        )
        with pytest.raises(ConfigurationError, match="workers or where"):
            run_experiment(cfg, tmp_path / "x", workers=2, where=ex)
    assert {**here, "wall_s": 0} == {**there, "wall_s": 0} and there["errors"] == 1
    for name in ("trials.jsonl", "table1/poses_06.jsonl"):
        mine, theirs = (
            sorted(load_trials(tmp_path / d / name), key=lambda r: r["trial"])
            for d in ("here", "there")
        )
        for a, b in zip(mine, theirs, strict=True):
            a.pop("wall_time_s"), b.pop("wall_time_s")
            assert a == b
