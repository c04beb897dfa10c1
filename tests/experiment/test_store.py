"""The results directory: damaged records cost themselves only, side files are rebuilt or named,
one run at a time. Synthetic records, no simulation."""

import base64
import json
import os
import subprocess
import sys

import pytest

from labkit.errors import ConfigurationError
from labkit.experiment.config import ExperimentConfig, trial_seed
from labkit.experiment.store import (
    DirectoryLock,
    ResultsStore,
    check_record,
    load_trials,
    read_records,
)
from tests.experiment.fake_rig import result_for

SEED = 5
N = 24


def record(i: int, seed: int = SEED) -> dict:
    r = result_for(i, trial_seed(seed, i))
    r.pop("states")
    return r


def line(rec) -> bytes:
    return (json.dumps(rec) + "\n").encode()


def config_json(**kw) -> dict:
    return ExperimentConfig(**{"trials": N, "seed": SEED, "table1_trials": 0, **kw}).to_json()


def make_store(tmp_path, warnings: list, **kw) -> ResultsStore:
    cfg = config_json(**kw)
    return ResultsStore(
        tmp_path,
        cfg,
        {"main": cfg["trials"]},
        seed_of=lambda i: trial_seed(cfg["seed"], i),
        warn=warnings.append,
    )


def write_run(tmp_path, body: bytes, config: dict | None = None) -> None:
    (tmp_path / "config.json").write_text(json.dumps(config or config_json()))
    (tmp_path / "trials.jsonl").write_bytes(body)


def rejected(tmp_path) -> list[dict]:
    path = tmp_path / "trials.rejected.jsonl"
    return [json.loads(s) for s in path.read_text().splitlines()] if path.exists() else []


def raw_of(entry: dict) -> bytes:
    if "raw" in entry:
        return entry["raw"].encode()
    return base64.b64decode(entry["raw_base64"])


# -- one record ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "change, why",
    [
        (lambda r: 3, "a JSON number"),
        (lambda r: [r], "a JSON list"),
        (lambda r: "trial 3", "a JSON string"),
        (lambda r: {k: v for k, v in r.items() if k != "trial"}, "'trial' is missing"),
        (lambda r: {**r, "trial": "3"}, "'trial' is \"3\", expected an integer"),
        (lambda r: {**r, "trial": True}, "'trial' is true, expected an integer"),
        (lambda r: {**r, "success": 1}, "'success' is 1, expected true or false"),
        (lambda r: {**r, "sim_time_s": float("nan")}, "expected a finite number"),
        (lambda r: {**r, "detail": None}, "'detail' is null"),
        (lambda r: {**r, "success": not r["success"]}, "disagrees with failure"),
        (lambda r: {**r, "success": False, "failure": "error"}, "without its traceback"),
        (lambda r: {**r, "trial": N}, f"trial {N} is outside this run (trials 0..{N - 1})"),
        (lambda r: {**r, "trial": -1}, "trial -1 is outside this run"),
        (lambda r: {**r, "seed": r["seed"] + 1}, "is not the seed of this run's trial 3"),
    ],
)
def test_check_record_names_what_is_wrong(change, why):
    good = record(3)
    seed_of = lambda i: trial_seed(SEED, i)  # noqa: E731
    assert check_record(good, N, seed_of) is None
    assert why in check_record(change(good), N, seed_of)


# -- damaged lines in trials.jsonl -----------------------------------------------------------------
DAMAGE = {
    "torn": b'{"trial": 7, "seed": 12, "succ',
    "binary": bytes(range(128, 256)),
    "zeroed": b"\0" * 180,
    "number": b"42",
    "list": b"[1, 2, 3]",
    "string": b'"trial 7"',
    "no trial": line({k: v for k, v in record(7).items() if k != "trial"})[:-1],
    "wrong type": line({**record(7), "success": "yes"})[:-1],
    "index 24": line({**record(7), "trial": 24})[:-1],
    "index -1": line({**record(7), "trial": -1})[:-1],
    "other seed": line({**record(7), "seed": 1})[:-1],
}


@pytest.mark.parametrize("kind", sorted(DAMAGE))
def test_a_damaged_middle_line_costs_that_line_only(tmp_path, kind):
    good = [line(record(i)) for i in range(N) if i != 7]
    bad = DAMAGE[kind]
    write_run(tmp_path, b"".join(good[:7]) + bad + b"\n" + b"".join(good[7:]))
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        recs = store.load("main")
    assert sorted(recs) == [i for i in range(N) if i != 7]  # every good record kept ...
    assert (tmp_path / "trials.jsonl").read_bytes() == b"".join(good)  # ... byte for byte
    (entry,) = rejected(tmp_path)  # the damaged line set aside, recoverable, with its reason
    assert raw_of(entry) == bad and entry["line"] == 8 and entry["file"] == "trials.jsonl"
    (warning,) = warnings  # named in one line
    assert "trials.jsonl line 8:" in warning and entry["reason"] in warning
    assert "set aside in trials.rejected.jsonl" in warning
    # the trial is named when the line still says which it was
    then = "not a trial of this run" if kind.startswith("index") else "trial 7 runs again"
    assert warning.endswith(then if bad.startswith(b'{"trial": ') else "its trial runs again")


def test_a_second_record_of_a_trial_is_set_aside_and_the_first_kept(tmp_path):
    first, second = record(3), {**record(3), "wall_time_s": 9.5}
    write_run(tmp_path, line(record(2)) + line(first) + line(second) + line(record(4)))
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        recs = store.load("main")
    assert recs[3] == first and sorted(recs) == [2, 3, 4]
    assert [json.loads(raw_of(e)) for e in rejected(tmp_path)] == [second]
    assert (
        len(warnings) == 1
        and "line 3: a second record of trial 3 (the first, line 2" in (warnings[0])
    )


def test_a_torn_last_line_is_set_aside_and_a_whole_one_kept(tmp_path):
    body = line(record(0)) + line(record(1))[:-1]  # the newline of a whole record lost
    write_run(tmp_path, body)
    with make_store(tmp_path, []) as store:
        store.check_config()
        assert sorted(store.load("main")) == [0, 1]
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0)) + line(record(1))
    assert not rejected(tmp_path)
    (tmp_path / "trials.jsonl").write_bytes(line(record(0)) + b'{"trial": 1, "se')
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        assert sorted(store.load("main")) == [0]
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0))
    assert "line 2: not JSON" in warnings[0] and "trial 1 runs again" in warnings[0]


def test_many_damaged_lines_are_named_in_a_bounded_number_of_warnings(tmp_path):
    write_run(tmp_path, b"garbage\n" * 30 + line(record(0)))
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        assert sorted(store.load("main")) == [0]
    assert len(warnings) == 11 and "20 more lines set aside" in warnings[-1]
    assert len(rejected(tmp_path)) == 30


def test_a_clean_file_is_not_rewritten(tmp_path):
    write_run(tmp_path, line(record(0)) + line(record(1)))
    before = os.stat(tmp_path / "trials.jsonl").st_ino
    with make_store(tmp_path, []) as store:
        store.check_config()
        store.load("main")
    assert os.stat(tmp_path / "trials.jsonl").st_ino == before
    assert not (tmp_path / "trials.rejected.jsonl").exists()


def test_load_trials_reads_without_changing_the_file(tmp_path, capsys):
    body = line(record(1)) + b"\0\0\0\n" + line(record(0)) + line({**record(2), "trial": 99})
    (tmp_path / "trials.jsonl").write_bytes(body)
    assert [r["trial"] for r in load_trials(tmp_path / "trials.jsonl")] == [0, 1, 99]
    assert [r["trial"] for r in load_trials(tmp_path / "trials.jsonl", N, SEED)] == [0, 1]
    assert (tmp_path / "trials.jsonl").read_bytes() == body
    assert "line 2: a zeroed line" in capsys.readouterr().err


def test_an_error_record_is_superseded_by_the_trials_re_run(tmp_path):
    err = {**record(1), "success": False, "failure": "error", "traceback": "Traceback ..."}
    err.update(move_to_target_s=None, target_to_station_s=None)
    write_run(tmp_path, line(record(0)) + line(err) + line(record(2)) + line(record(1)))
    reading = read_records(tmp_path / "trials.jsonl", N, lambda i: trial_seed(SEED, i))
    assert reading.records[1] == record(1) and list(reading.records) == [0, 2, 1]
    (old,) = reading.set_aside
    assert not old.damaged and "superseded" in old.reason and json.loads(old.raw) == err


def test_error_records_re_run_through_the_store_are_set_aside_when_it_finishes(tmp_path):
    err = {**record(1), "success": False, "failure": "error", "traceback": "Traceback ..."}
    err.update(move_to_target_s=None, target_to_station_s=None)
    write_run(tmp_path, line(record(0)) + line(err))
    with make_store(tmp_path, []) as store:
        store.check_config()
        assert store.load("main")[1] == err
        store.append("main", record(1))
        store.finish()
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0)) + line(record(1))
    assert [json.loads(raw_of(e)) for e in rejected(tmp_path)] == [err]


def test_append_refuses_a_record_that_could_not_be_read_back(tmp_path):
    with make_store(tmp_path, []) as store:
        store.check_config()
        store.load("main")
        with pytest.raises(ValueError, match="outside this run"):
            store.append("main", {**record(0), "trial": N})
        with pytest.raises(ValueError, match="finite number"):
            store.append("main", {**record(0), "sim_time_s": float("inf")})
        store.append("main", record(0))
        with pytest.raises(ValueError, match="already recorded"):
            store.append("main", record(0))
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0))


# -- config.json -----------------------------------------------------------------------------------
def test_config_is_written_with_the_first_record_only(tmp_path):
    with make_store(tmp_path, []) as store:
        store.check_config()
        store.load("main")
        assert not (tmp_path / "config.json").exists()
        store.append("main", record(0))
        assert json.loads((tmp_path / "config.json").read_text()) == config_json()


def test_records_of_another_configuration_are_refused(tmp_path):
    write_run(tmp_path, line(record(0)), config=config_json(closed_loop=True))
    with pytest.raises(ConfigurationError, match="another configuration.*closed_loop"):
        with make_store(tmp_path, []) as store:
            store.check_config()
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0))


def test_a_config_without_records_does_not_block_other_options(tmp_path):
    write_run(tmp_path, b"", config=config_json(closed_loop=True))
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        store.load("main")
        store.append("main", record(0))
    assert "recorded no trial" in warnings[0]
    assert json.loads((tmp_path / "config.json").read_text()) == config_json()


@pytest.mark.parametrize("body", [b'{"trials": 24, "se', b"\xff\xfe", b"[1, 2]", b""])
def test_an_unreadable_config_with_records_says_what_to_do(tmp_path, body):
    write_run(tmp_path, line(record(0)))
    (tmp_path / "config.json").write_bytes(body)
    with pytest.raises(ConfigurationError) as info:
        with make_store(tmp_path, []) as store:
            store.check_config()
    msg = str(info.value)
    assert f"{tmp_path / 'config.json'} cannot be read" in msg
    assert f"delete {tmp_path / 'config.json'} to start over" in msg and "another --out" in msg
    assert (tmp_path / "trials.jsonl").read_bytes() == line(record(0))


def test_an_unreadable_config_without_records_is_replaced(tmp_path):
    (tmp_path / "config.json").write_bytes(b"\0\0\0\0")
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        store.load("main")
        store.append("main", record(0))
    assert "cannot be read" in warnings[0]
    assert json.loads((tmp_path / "config.json").read_text()) == config_json()


def test_records_without_a_config_are_set_aside_whole(tmp_path):
    """Deleting config.json starts over; the old records are kept aside, not deleted."""
    body = line(record(0)) + line(record(1))
    (tmp_path / "trials.jsonl").write_bytes(body)
    warnings = []
    with make_store(tmp_path, warnings) as store:
        store.check_config()
        assert store.load("main") == {}
    assert b"".join(raw_of(e) + b"\n" for e in rejected(tmp_path)) == body
    assert "2 records set aside" in warnings[0] and "starting over" in warnings[0]


# -- setups.json -----------------------------------------------------------------------------------
INPUTS = {"main": dict(calibration_poses=24, template_views=4, setup_seed=SEED, faults={})}
ENTRY = dict(
    inputs=INPUTS["main"],
    calibration_poses=24,
    markers_seen=24,
    reprojection_rms_px=0.3,
    calibration_sim_s=40.0,
    training_sim_s=2.0,
    T_BC_error_mm=1.0,
    T_BC_error_deg=0.1,
    T_BC=[[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]],
)


@pytest.mark.parametrize(
    "body, why",
    [
        (b'{"main": {"inp', "cannot be read"),
        (b"[]", "cannot be read"),
        (json.dumps({"main": {**ENTRY, "markers_seen": None}}).encode(), "markers_seen is None"),
        (json.dumps({"main": {**ENTRY, "T_BC": [[1.0]]}}).encode(), "T_BC is not a 4x4"),
        (json.dumps({"main": {**ENTRY, "inputs": {}}}).encode(), "other set-up inputs"),
    ],
)
def test_a_damaged_setups_file_is_named_and_left_out(tmp_path, body, why):
    (tmp_path / "setups.json").write_bytes(body)
    warnings = []
    with make_store(tmp_path, warnings) as store:
        assert store.read_setups(INPUTS) == {}
        (tmp_path / "setups.json").write_text(json.dumps({"main": ENTRY}))
        assert store.read_setups(INPUTS) == {"main": ENTRY}
    assert len(warnings) == 1 and why in warnings[0] and "computed again" in warnings[0]


def test_side_files_are_written_atomically(tmp_path):
    with make_store(tmp_path, []) as store:
        store.write_summary({"trials": 1})
        store.write_setups({"main": ENTRY})
    assert json.loads((tmp_path / "summary.json").read_text()) == {"trials": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "setups.json", "summary.json"]


# -- the lock --------------------------------------------------------------------------------------
HOLD = (
    "import sys; from labkit.experiment.store import DirectoryLock; "
    "lock = DirectoryLock(sys.argv[1]); lock.acquire(); print('held', flush=True); sys.stdin.read()"
)


@pytest.fixture
def held_lock(tmp_path):
    """A second process that holds the directory's lock until the test ends."""
    proc = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline() == "held\n"
    yield proc
    proc.stdin.close()
    proc.wait(timeout=30)


def test_a_directory_in_use_is_refused_with_the_owners_process_id(tmp_path, held_lock):
    with pytest.raises(ConfigurationError, match=rf"in use .*\(process {held_lock.pid}\)"):
        DirectoryLock(tmp_path).acquire()


def test_a_second_experiment_is_refused_before_it_writes(tmp_path, held_lock, capsys):
    from labkit.cli import main

    argv = ["experiment", "--trials", "2", "--table1-trials", "0", "--out", str(tmp_path)]
    assert main(argv + ["--no-progress"]) == 2
    assert f"process {held_lock.pid}" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock"]


def test_a_stale_lock_is_taken_over_with_a_note(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    (tmp_path / ".lock").write_text(dead.stdout)
    notes = []
    with DirectoryLock(tmp_path, warn=notes.append):
        assert (tmp_path / ".lock").read_text() == f"{os.getpid()}\n"
    (note,) = notes
    assert f"taking over from process {dead.stdout.strip()}" in note
    assert (tmp_path / ".lock").read_text() == ""  # let go: no process named
    with DirectoryLock(tmp_path, warn=notes.append):
        pass
    assert len(notes) == 1
