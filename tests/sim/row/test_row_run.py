"""One short row harvest end to end (a 1 m row, two plants; tens of seconds: marked slow), its
JSON document and its recording's replay."""

import json

import numpy as np
import pytest

from labkit.sim.row.harvest import run_row

KEYS = (
    "ripe", "reachable", "harvested", "failures", "collisions", "safety_stops",
    "localisation_rmse_m", "max_localisation_error_m", "distance_m", "sim_time_s",
    "wall_time_s",
)  # fmt: skip


@pytest.mark.slow
def test_a_short_row_is_harvested_and_replays(tmp_path):
    path = tmp_path / "row.npz"
    r = run_row(1, length=1.0, people=1, record=path)
    doc = r.to_json()
    assert set(KEYS) <= set(doc) and json.loads(json.dumps(doc)) == doc
    assert r.completed, r.detail
    assert r.collisions == 0
    assert 0 < r.reachable <= r.ripe and r.harvested <= r.ripe
    assert r.harvested >= r.reachable - 1  # the pipeline takes (nearly) all it can reach
    assert r.stops >= 1 and r.pick_attempts >= r.harvested
    assert r.localisation_rmse_m < 0.05 and r.distance_m > 2 * 1.0
    from labkit.viz.cli import load_replay
    from labkit.viz.meshcat_views.row import show_row_replay
    from labkit.viz.meshcat_views.scene import scene

    rec = load_replay(path)
    assert rec["scenario"] == "row" and len(rec["t"]) > 10
    taken = np.flatnonzero(rec["items"][-1] == 0)
    assert len(taken) >= r.harvested  # the harvested peppers left their plants
    _, anim = show_row_replay(rec, scene(live=False))
    assert len(anim.clips) > 3
