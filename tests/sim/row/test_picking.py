"""The row's picker: its greenhouse set-up, calibrated once and kept on disk."""

from dataclasses import replace

import numpy as np
import pytest

from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE
from labkit.sim.greenhouse.rig import GreenhouseRig
from labkit.sim.row import picking
from labkit.sim.row.layout import RIPE_COLOURS, RowLayout, sample_row_scene


@pytest.mark.slow  # one real set-up (about 2 s)
def test_the_set_up_is_stored_and_read_back_exactly(tmp_path, monkeypatch):
    monkeypatch.setenv("LABKIT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(picking, "_OFFSETS", {})
    calls = []
    setup = GreenhouseRig.setup

    def counted(self):
        calls.append(self)
        return setup(self)

    monkeypatch.setattr(GreenhouseRig, "setup", counted)
    scene = sample_row_scene(0, RowLayout(n_rows=1, row_length=2.0))
    first = picking.RowPicker(scene)
    first.close()
    path = picking.calibration_path(DEFAULT_GREENHOUSE)
    assert len(calls) == 1 and path.is_file() and path.is_relative_to(tmp_path)
    monkeypatch.setattr(picking, "_OFFSETS", {})  # a new process
    second = picking.RowPicker(scene)
    second.close()
    assert len(calls) == 1  # read from the disk, not calibrated again
    for c in RIPE_COLOURS:
        np.testing.assert_array_equal(second.vision.offsets[c], first.vision.offsets[c])
        np.testing.assert_array_equal(second.vision.stem_offsets[c], first.vision.stem_offsets[c])


def test_another_rig_or_a_spoilt_file_calibrates_afresh(tmp_path, monkeypatch):
    monkeypatch.setenv("LABKIT_CACHE_DIR", str(tmp_path))
    other = replace(DEFAULT_GREENHOUSE, baseline=DEFAULT_GREENHOUSE.baseline + 0.01)
    path = picking.calibration_path(DEFAULT_GREENHOUSE)
    assert picking.calibration_path(other) != path
    path.parent.mkdir(parents=True)
    path.write_text('{"offsets": {"red": [1, 2]}}')
    assert picking._load_offsets(path) is None
    offsets = ({c: np.array([0.1, -0.2, 1 / 3]) for c in RIPE_COLOURS},) * 2
    picking._store_offsets(path, offsets)
    back = picking._load_offsets(path)
    for c in RIPE_COLOURS:
        np.testing.assert_array_equal(back[0][c], offsets[0][c])
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left
