"""The log-odds grid and the ROS map files."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.mobile.grid import (
    FREE,
    L_CLAMP,
    L_FREE,
    L_OCC,
    OCCUPIED,
    UNKNOWN,
    LogOddsGrid,
    OccupancyMap,
    load_map,
    save_map,
)
from labkit.mobile.lidar import LidarSpec

from .conftest import room_ranges


def test_log_odds_add_and_clamp():
    g = LogOddsGrid((0.0, 0.0), (2, 3), 1.0)
    g.update_cells(hits=[(0, 0), (0, 0)], free=[(0, 0), (1, 2), (9, 9)])  # one update per scan
    assert g.log_odds[0, 0] == pytest.approx(L_OCC)  # hit wins over free in the same scan
    assert g.log_odds[1, 2] == pytest.approx(L_FREE)
    assert np.isclose(g.probabilities()[0, 0], 0.7)  # p = 1 - 1 / (1 + e^l)
    for _ in range(100):
        g.update_cells(hits=[(0, 1)], free=[])
    assert g.log_odds[0, 1] == L_CLAMP


def test_a_scan_in_a_room_marks_walls_occupied_and_the_inside_free():
    spec = LidarSpec()
    pose = np.array([2.6, 1.9, 0.3])
    g = LogOddsGrid((-0.2, -0.2), (88, 128), 0.05)
    for _ in range(5):
        g.insert_scan(pose, room_ranges(pose, spec), spec.angles, max_range=12.0)
    m = g.to_map()
    c = m.centres()
    ys = np.linspace(1.5, 2.5, 21)
    i, j = m.cells_of(np.stack([np.full(21, 6.01), ys], axis=-1)).T  # the wall's face cells
    assert np.all(m.state[i, j] == OCCUPIED)
    i, j = m.cells_of(np.stack([np.full(21, 5.9), ys], axis=-1)).T  # and just in front
    assert np.all(m.state[i, j] == FREE)
    near = np.hypot(c[..., 0] - pose[0], c[..., 1] - pose[1]) < 0.4
    assert np.all(m.state[near] == FREE)
    assert np.all(m.state[c[..., 0] > 6.1] == UNKNOWN)  # behind the wall: never seen


def test_no_return_says_nothing():
    g = LogOddsGrid((0.0, 0.0), (10, 10), 0.1)
    g.insert_scan(np.array([0.5, 0.5, 0.0]), np.full(4, np.inf), np.linspace(0, 3, 4))
    assert not g.log_odds.any()


def test_save_and_load_round_trip_in_ros_orientation(tmp_path):
    state = np.full((3, 4), FREE, dtype=np.int8)
    state[2, 0] = OCCUPIED  # top-left in the image: the largest y, the smallest x
    state[0, 3] = UNKNOWN
    m = OccupancyMap(state, 0.05, (-1.25, 2.5))
    pgm, yaml = save_map(m, tmp_path)
    data = pgm.read_bytes()
    assert data.startswith(b"P5")
    pixels = np.frombuffer(data[-12:], dtype=np.uint8).reshape(3, 4)
    assert pixels[0, 0] == 0 and pixels[2, 3] == 205 and pixels[1, 1] == 254
    text = yaml.read_text()
    for key in ("image:", "resolution:", "origin:", "negate:", "occupied_thresh:", "free_thresh:"):
        assert key in text
    back = load_map(tmp_path)
    assert np.array_equal(back.state, state) and back.origin == (-1.25, 2.5)
    assert back.resolution == 0.05


def test_load_a_map_saver_style_yaml_with_negate_and_comments(tmp_path):
    img = np.array([[0, 255], [128, 250]], dtype=np.uint8)  # negate: 255 is occupied
    (tmp_path / "m.pgm").write_bytes(b"P5\n# a comment\n2 2\n255\n" + img.tobytes())
    (tmp_path / "map.yaml").write_text(
        "# from map_saver\nimage: 'm.pgm'\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 1\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    m = load_map(tmp_path)
    assert m.state[::-1].tolist() == [[FREE, OCCUPIED], [UNKNOWN, OCCUPIED]]


def test_load_map_says_what_is_missing(tmp_path):
    with pytest.raises(ConfigurationError, match="labkit map"):
        load_map(tmp_path)
    (tmp_path / "map.yaml").write_text("image: map.pgm\n")
    with pytest.raises(ConfigurationError, match="lacks"):
        load_map(tmp_path)
    (tmp_path / "map.yaml").write_text("image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    (tmp_path / "map.pgm").write_bytes(b"P2\n1 1\n255\n0")
    with pytest.raises(ConfigurationError, match="P5"):
        load_map(tmp_path)
