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


def test_pooled_map_takes_each_cell_from_its_most_occupied_seen_sub_cell():
    g = LogOddsGrid((0.0, 0.0), (2, 6), 0.5)
    f = 4 * L_FREE  # p = 0.16 < 0.196: free
    g.log_odds[:] = [[f, 0.0, f, f, 0.0, 0.0], [f, f, f, 2 * L_OCC, 0.0, 0.0]]
    m = g.to_map(pool=2)
    assert m.resolution == 1.0 and m.origin == (0.0, 0.0)
    # all seen sub-cells free (one unseen): free; one sub-cell occupied: occupied; none seen
    assert m.state.tolist() == [[FREE, OCCUPIED, UNKNOWN]]
    g.log_odds[0, 0] = L_OCC  # p = 0.7 > 0.65: the cell now occupied, whatever the rest say
    assert g.to_map(pool=2).state[0, 0] == OCCUPIED
    g.log_odds[0, 0] = 0.5 * L_FREE  # p = 0.45: neither free nor occupied, so not free
    assert g.to_map(pool=2).state[0, 0] == UNKNOWN
    assert np.array_equal(g.to_map(pool=1).state, g.to_map().state)
    with pytest.raises(ConfigurationError, match="divisor"):
        g.to_map(pool=4)


def test_a_beam_through_a_cell_clears_only_the_sub_cells_it_crosses():
    """Returns end in the top of a 1 m cell, more beams pass through its bottom: laid at 1 m the
    passes wipe the cell out; laid at 0.2 m and pooled, the returns' sub-cell keeps it."""
    coarse = LogOddsGrid((0.0, 0.0), (1, 4), 1.0)
    fine = LogOddsGrid((0.0, 0.0), (5, 20), 0.2)
    one = np.zeros(1)
    for g in (coarse, fine):
        for _ in range(2):  # a return at (2.95, 0.9): cell (0, 2), sub-cell (4, 14)
            g.insert_scan(np.array([0.1, 0.9, 0.0]), np.array([2.85]), one)
        for _ in range(8):  # a beam along y = 0.1 through cell (0, 2), ending in cell (0, 3)
            g.insert_scan(np.array([0.1, 0.1, 0.0]), np.array([3.8]), one)
    assert coarse.to_map().state[0, 2] == FREE
    assert fine.log_odds[4, 14] == pytest.approx(2 * L_OCC)
    assert fine.log_odds[0, 10:15] == pytest.approx(8 * L_FREE)
    assert fine.to_map(pool=5).occupied.tolist() == [[False, False, True, True]]


def test_the_beams_cross_exactly_their_cells():
    """Along a row's centre line a beam marks that row's cells up to half a cell short of its
    return (x = 6.3) and the cell ``behind`` it hit; an oblique one an 8-connected path of
    cells it passes through (Bresenham's), every cell it crosses more than a little."""
    g = LogOddsGrid((0.0, 0.0), (5, 8), 1.0)
    g.insert_scan(np.array([0.5, 2.5, 0.0]), np.array([5.8]), np.zeros(1), behind=0.8)
    assert np.flatnonzero(g.log_odds[2] < 0).tolist() == [0, 1, 2, 3, 4, 5]  # to x = 5.8
    assert g.log_odds[2, 7] == pytest.approx(L_OCC) and np.count_nonzero(g.log_odds) == 7
    g = LogOddsGrid((0.0, 0.0), (40, 40), 0.1)
    o, a = np.array([0.23, 0.41]), 0.5
    g.insert_scan(np.array([*o, 0.0]), np.array([3.0]), np.array([a]))
    d = np.array([np.cos(a), np.sin(a)])
    c = _centres_of(g) - o
    off = np.abs(c[..., 0] * d[1] - c[..., 1] * d[0])  # the cells' centres' distance to the line
    along = c @ d
    on = (along > 0.3) & (along < 2.9)  # OpenCV rounds the start to its pixel
    crosses = off <= 0.05 * (abs(d[0]) + abs(d[1]))  # the line passes through the square
    free = g.log_odds < 0
    assert np.all(crosses[free]) and np.all(free[on & (off < 0.03)])
    rows, cols = np.nonzero(free)
    order = np.argsort(along[rows, cols])  # along the beam, each cell a neighbour of the last
    steps = np.maximum(np.abs(np.diff(rows[order])), np.abs(np.diff(cols[order])))
    assert len(rows) >= 25 and np.all(steps == 1)


def _centres_of(g):
    from labkit.mobile.grid import OccupancyMap

    return OccupancyMap(np.zeros(g.shape, np.int8), g.resolution, g.origin).centres()
