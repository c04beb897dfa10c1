"""The greenhouse rows' drawing and scenes (no PyBullet)."""

import subprocess
import sys

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.sim.row.layout import (
    DOCK_ERROR,
    RowLayout,
    drawing_in_map,
    drawing_outline,
    in_dock_frame,
    sample_row_scene,
    survey_route,
    true_occupancy,
)

SMALL = RowLayout(n_rows=2, row_length=3.0)


def test_layout_and_mobile_algorithms_do_not_load_pybullet():
    code = (
        "import sys\nimport labkit.sim.row, labkit.sim.row.layout, labkit.mobile.localise\n"
        "import labkit.mobile.mapping, labkit.mobile.grid\n"
        "sys.exit(1 if 'pybullet' in sys.modules else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_same_seed_same_scene_and_seeds_differ():
    a, b, c = sample_row_scene(3, SMALL), sample_row_scene(3, SMALL), sample_row_scene(4, SMALL)
    assert a == b and a != c
    assert {s.kind for s in a.solids} >= {
        "wall",
        "gutter",
        "block",
        "post",
        "pipe",
        "crate",
        "trolley",
    }


def test_rows_hold_the_greenhouse_plants_with_ripe_and_unripe_peppers():
    s = sample_row_scene(0)
    assert len(s.plants) == 3 * 12
    ripe = [r for p in s.plants for r in p.ripe]
    assert any(ripe) and not all(ripe) and s.n_ripe == sum(ripe)
    for plant in s.plants:  # every pepper hangs on the path side of its plant, above the lidar
        for hp in plant.peppers:
            assert (hp.branch[1] - plant.y) * plant.side > 0
            assert hp.centre[2] > 0.6


def test_the_dock_is_off_the_drawing_by_at_most_the_builders_error():
    for seed in range(10):
        s = sample_row_scene(seed, SMALL)
        e = np.abs(np.asarray(s.dock) - SMALL.dock)
        assert np.all(e <= DOCK_ERROR) and np.any(e > 0)


def test_the_survey_route_visits_every_path_inside_the_walls():
    L = SMALL
    r = survey_route(L)
    x0, y0, x1, y1 = L.interior
    assert np.all((r[:, 0] > x0) & (r[:, 0] < x1) & (r[:, 1] > y0) & (r[:, 1] < y1))
    assert set(np.round(r[:, 1], 6)) == set(np.round(L.path_y, 6))
    dock_in_M = in_dock_frame([L.dock[:2]], L)
    np.testing.assert_allclose(dock_in_M, [[0.0, 0.0]], atol=1e-12)


def test_true_occupancy_of_a_post_by_hand():
    """In W (pose_WM = identity), 5 cm cells aligned on the post at (3, 0): its 10 cm square
    covers exactly 2 x 2 cells; the pots and the gutter's block at the lidar's height too."""
    s = sample_row_scene(0, SMALL)
    occ = true_occupancy(s, (2.9, -0.1), (4, 4), 0.05, pose_WM=(0.0, 0.0, 0.0))
    assert occ.tolist() == [[False] * 4, [False, True, True, False], [False, True, True, False],
                            [False] * 4]  # fmt: skip
    # at z = 0.1 the gutter (30 cm wide, ending at the row's end x = 3) is cut as well
    low = true_occupancy(s, (2.9, -0.1), (4, 4), 0.05, z=0.1, pose_WM=(0.0, 0.0, 0.0))
    assert low.astype(int).tolist() == [[1, 1, 0, 0], [1, 1, 1, 0], [1, 1, 1, 0], [1, 1, 0, 0]]


def test_people_walk_to_and_fro_inside_the_far_headland():
    s = sample_row_scene(1, SMALL, people=2)
    assert len(s.people) == 2
    x0, y0, x1, y1 = SMALL.interior
    for p in s.people:
        track = np.array([p.position(t) for t in np.linspace(0, 60, 200)])
        assert np.all(track[:, 0] > SMALL.row_length) and np.all(track[:, 1] > y0)
        assert np.all(track[:, 1] < y1)
        assert np.ptp(track[:, 1]) > 1.0


def test_bad_layouts_are_refused():
    with pytest.raises(ConfigurationError):
        RowLayout(n_rows=0)
    with pytest.raises(ConfigurationError):
        sample_row_scene(0, people=-1)


def test_people_do_not_move_the_dock_or_anything_solid():
    """The map is made without people and used with them: one map frame (the dock) either way
    (the dock used to be drawn after the people, 5 cm off with two of them)."""
    a, b = sample_row_scene(3, SMALL), sample_row_scene(3, SMALL, people=2)
    assert a.dock == b.dock and a.solids == b.solids and a.plants == b.plants


def _true_map(scene, res=0.05):
    """A map in the frame of the scene's real dock holding the true occupancy's surface cells
    (the cells with a free neighbour, which the lidar sees; the crate and the trolley
    included: the drawing does not have them)."""
    from labkit.mobile.grid import FREE, OCCUPIED, OccupancyMap

    x0, y0, x1, y1 = scene.layout.interior
    corners = in_dock_frame([[x0 - 0.3, y0 - 0.3], [x1 + 0.3, y1 + 0.3]], scene.layout)
    shape = tuple(int(v) for v in np.ceil((corners[1] - corners[0]) / res)[::-1])
    occ = true_occupancy(scene, tuple(corners[0]), shape, res)
    inner = occ.copy()
    inner[1:-1, 1:-1] &= occ[:-2, 1:-1] & occ[2:, 1:-1] & occ[1:-1, :-2] & occ[1:-1, 2:]
    occ &= ~inner
    return OccupancyMap(np.where(occ, OCCUPIED, FREE).astype(np.int8), res, tuple(corners[0]))


@pytest.mark.parametrize("seed", [2, 7])
def test_the_drawing_is_found_in_the_map_where_the_real_dock_put_it(seed):
    """The real dock is off the drawing's (seeds 2 and 7: 3-4 cm, 0.75 degree): the drawing
    registered to the map lands within 1 cm and 0.1 degree of the truth (pose_MW = the real
    dock's inverse), where the drawing's dock alone is 3 cm or more off."""
    from labkit.mobile.se2 import inverse, points_to

    scene = sample_row_scene(seed, SMALL)
    truth = inverse(scene.dock)
    found = drawing_in_map(_true_map(scene), SMALL)
    far = np.array([[SMALL.row_length + 0.45, y] for y in (-0.6, 0.6, 2.2)])  # the turns
    err = np.linalg.norm(points_to(found, far) - points_to(truth, far), axis=1)
    naive = np.linalg.norm(points_to(inverse(SMALL.dock), far) - points_to(truth, far), axis=1)
    assert err.max() < 0.01 and abs(found[2] - truth[2]) < np.radians(0.1)
    assert naive.min() > 0.03


def test_the_outline_lies_on_the_solids_faces_and_an_empty_map_is_refused():
    from labkit.mobile.grid import FREE, OccupancyMap

    p, n = drawing_outline(SMALL)
    blocks = [s for s in sample_row_scene(0, SMALL).solids if s.kind == "block"]
    b = blocks[0]
    on_b = np.all(np.abs(p - b.centre) <= np.asarray(b.size) + 1e-9, axis=1)
    # each point on the block lies on its boundary, its normal pointing out of it
    assert on_b.sum() >= 4 * 15
    assert np.all(np.einsum("ij,ij->i", p[on_b] - b.centre, n[on_b]) > 0)
    empty = OccupancyMap(np.full((40, 40), FREE, np.int8), 0.05, (-2.0, -1.0))
    with pytest.raises(ConfigurationError, match="occupied cells"):
        drawing_in_map(empty, SMALL)
