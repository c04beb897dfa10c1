"""The mapping and localisation drives, scored (seconds each: marked slow)."""

import inspect
from pathlib import Path

import numpy as np
import pytest

from labkit.mobile.grid import load_map, save_map
from labkit.sim.row import runs
from labkit.sim.row.layout import RowLayout

TINY = RowLayout(n_rows=1, row_length=1.0)
#: The map `labkit map --seed 0 --rows 1 --length 1` writes (the CLI's tests use it too).
SAVED = Path(__file__).parents[2] / "mobile" / "data" / "map_1x1"


@pytest.fixture(scope="module")
def mapped():
    return runs.run_mapping(0, TINY)


@pytest.mark.slow
def test_mapping_beats_odometry_and_matches_the_truth(mapped):
    r = mapped
    assert r.completed and r.scans > 100
    assert r.trajectory_rmse_m < 0.02 and r.trajectory_rmse_m < 0.3 * r.odometry_rmse_m
    assert r.iou > 0.7
    # the map shows the plant's rockwool block, known to the scorer only
    assert np.sum(r.map.occupied & r.truth) > 0.7 * np.sum(r.truth & ~_hidden(r.truth))


def _hidden(t):
    p = np.pad(t, 1)
    return t & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]


@pytest.mark.slow
def test_same_seed_same_map_bit_for_bit(mapped, tmp_path):
    again = runs.run_mapping(0, TINY)
    assert np.array_equal(again.map.state, mapped.map.state)
    assert np.array_equal(again.poses, mapped.poses)
    save_map(mapped.map, tmp_path)
    assert (tmp_path / "map.pgm").read_bytes() == (SAVED / "map.pgm").read_bytes()


@pytest.mark.slow
def test_localisation_in_the_saved_map():
    res = runs.run_localisation(load_map(SAVED), 0, seed=3, layout=TINY, path=1, particles=200)
    assert res.completed and res.scans > 50
    assert res.rmse_m < 0.03 and res.max_error_m < 0.06
    assert res.converged_after_s < 5.0


def test_the_drives_see_the_world_only_through_the_io():
    """The controllers' loops read the base's truth only into the score (after each update)."""
    for fn in (runs.run_mapping, runs.run_localisation):
        src = inspect.getsource(fn)
        reads = [ln.strip() for ln in src.splitlines() if "world.pose" in ln]
        assert reads and all("scoring" in ln or "truth" in ln for ln in reads), reads


def test_map_iou_leaves_out_what_no_beam_reaches():
    from labkit.mobile.grid import FREE, OCCUPIED, UNKNOWN, OccupancyMap

    truth = np.zeros((6, 6), bool)
    truth[1:5, 1:5] = True  # a 4 x 4 block: its 2 x 2 inside is hidden
    state = np.full((6, 6), FREE, np.int8)
    state[truth & ~_hidden(truth)] = OCCUPIED
    m = OccupancyMap(state, 1.0, (0.0, 0.0))
    room = [[-5, -5], [10, -5], [10, 10], [-5, 10]]
    assert runs.map_iou(m, truth, room) == 1.0
    state[0, 0] = OCCUPIED
    assert runs.map_iou(OccupancyMap(state, 1.0, (0.0, 0.0)), truth, room) == pytest.approx(12 / 13)
    state[1, 1] = UNKNOWN  # a true cell the map never saw: a miss, unless only the seen count
    m = OccupancyMap(state, 1.0, (0.0, 0.0))
    assert runs.map_iou(m, truth, room) == pytest.approx(11 / 13)
    assert runs.map_iou(m, truth, room, observed_only=True) == pytest.approx(11 / 12)
