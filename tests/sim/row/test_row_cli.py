"""``labkit row``'s output and its --map check, with the harvest replaced by a known result (the
real run is tests/test_cli.py's slow --json test and test_row_run.py)."""

import json

import numpy as np
import pytest

from labkit.cli import main
from labkit.sim.row import harvest
from labkit.sim.row.harvest import RowResult


def _result(**kw) -> RowResult:
    base = dict(
        seed=4, rows=1, people=2, ripe=9, reachable=8, harvested=7, harvest_rate=0.875,
        failures={"occluded": 1}, pick_attempts=8, stops=6, sensed=9, looks=40, collisions=0,
        collided_with={}, safety_stops=3, localisation_rmse_m=0.0123,
        max_localisation_error_m=0.031, distance_m=9.5, sim_time_s=200.0, wall_time_s=40.0,
        cpu_time_s=25.0, real_time_factor=5.0, real_time_factor_cpu=8.0, map_iou=0.8,
        mapping_wall_time_s=7.0, completed=True, failure=None, detail="",
        errors_m=np.array([0.01, 0.02]),
    )  # fmt: skip
    base.update(kw)
    return RowResult(**base)


@pytest.fixture
def fake_run(monkeypatch):
    calls = []

    def run_row(seed, **kw):
        calls.append((seed, kw))
        return _result(seed=seed)

    monkeypatch.setattr(harvest, "run_row", run_row)
    return calls


def test_the_summary_names_the_figures(fake_run, capsys):
    assert main(["row", "--seed", "4", "--length", "2", "--people", "2"]) == 0
    out = capsys.readouterr().out
    assert "7 of 8 reachable ripe peppers (88 %; 9 ripe in all)" in out
    assert "occluded 1" in out and "collisions 0, safety stops 3" in out
    assert "RMSE 1.2 cm (max 3.1 cm)" in out
    assert fake_run == [(4, dict(rows=1, people=2, record=None, length=2.0, map=None))]


def test_json_is_one_document_with_the_issues_keys(fake_run, capsys):
    assert main(["row", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for k in ("ripe", "reachable", "harvested", "failures", "collisions", "safety_stops",
              "localisation_rmse_m", "max_localisation_error_m", "distance_m", "sim_time_s",
              "wall_time_s"):  # fmt: skip
        assert k in doc
    assert "errors_m" not in doc


def test_a_map_of_another_greenhouse_is_refused(fake_run, tmp_path, capsys):
    (tmp_path / "greenhouse.json").write_text(json.dumps({"seed": 3, "rows": 1, "length": 6.0}))
    assert main(["row", "--seed", "4", "--map", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "seed 3" in err and "not seed 4" in err and len(err.strip().splitlines()) == 1
    assert fake_run == []


@pytest.fixture
def fake_bus(monkeypatch):
    from labkit.bus import row as bus_row

    calls = []

    def run_row_processes(seed, **kw):
        calls.append((seed, kw))
        out = _result(seed=seed).to_json()
        return out, {"world_digest": "0" * 64, "process_restarts": 0, "events": []}

    monkeypatch.setattr(bus_row, "run_row_processes", run_row_processes)
    return calls


def test_processes_run_on_the_bus_and_say_so(fake_run, fake_bus, capsys, tmp_path):
    trace = tmp_path / "t.jsonl"
    assert main(["row", "--seed", "4", "--processes", "--json", "--trace", str(trace)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["harvested"] == 7 and (doc["process_restarts"], doc["bus_events"]) == (0, [])
    assert fake_run == [] and len(fake_bus) == 1
    assert fake_bus[0][1]["trace"] == str(trace) and fake_bus[0][1]["map_dir"] is None
    assert fake_bus[0][1]["kill"] == [] and fake_bus[0][1]["record"] is None
    assert main(["row", "--seed", "4", "--processes"]) == 0
    assert "ran as 4 processes" in capsys.readouterr().out


def test_processes_record_and_kill_the_coordinator_as_asked(fake_run, fake_bus, tmp_path):
    rec = tmp_path / "r.npz"
    argv = ["row", "--processes", "--record", str(rec), "--kill", "coordinator@3"]
    assert main(argv) == 0
    assert fake_run == [] and fake_bus[0][1]["record"] == str(rec)  # the simulator records
    assert fake_bus[0][1]["kill"] == [("coordinator", 3.0)]


@pytest.mark.parametrize(
    "argv, says",
    [
        (["--kill", "mobile@3"], "--kill needs --processes"),
        (["--trace", "t.jsonl"], "--trace needs --processes"),
    ],
)
def test_bad_combinations_are_one_line_each(fake_run, fake_bus, capsys, monkeypatch, tmp_path,
                                            argv, says):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert main(["row", *argv]) == 2
    err = capsys.readouterr().err
    assert says in err and len(err.strip().splitlines()) == 1
    assert fake_run == [] and fake_bus == []


def test_a_damaged_map_is_one_line_before_any_process_starts(fake_bus, tmp_path, capsys):
    (tmp_path / "greenhouse.json").write_text(json.dumps({"seed": 4, "rows": 1, "length": 6.0}))
    (tmp_path / "map.yaml").write_text(
        "image: map.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "map.pgm").write_bytes(b"garbage")
    assert main(["row", "--seed", "4", "--map", str(tmp_path), "--processes"]) == 2
    err = capsys.readouterr().err
    assert "map.pgm" in err and len(err.strip().splitlines()) == 1
    assert fake_bus == []
