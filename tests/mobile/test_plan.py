"""A* against scipy's Dijkstra on the same grid graph; the stops' cover of the peppers."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from labkit.errors import NoPathError
from labkit.mobile.costmap import INSCRIBED, build_costmap
from labkit.mobile.grid import FREE, OCCUPIED, OccupancyMap
from labkit.mobile.odometry import DiffDriveSpec
from labkit.mobile.plan import (
    COST_WEIGHT,
    WorkingWindow,
    astar,
    path_length,
    peppers_in_base,
    picking_stops,
)


def grid_graph(cm, weight):
    """The 8-connected graph of the passable cells, written independently of plan.py."""
    h, w = cm.shape
    ok = cm.cost < INSCRIBED
    mult = 1.0 + weight * cm.cost.astype(float) / 252.0
    rows, cols, vals = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if not (di or dj):
                continue
            i, j = np.mgrid[0:h, 0:w]
            ii, jj = i + di, j + dj
            inb = (ii >= 0) & (ii < h) & (jj >= 0) & (jj < w)
            i, j, ii, jj = i[inb], j[inb], ii[inb], jj[inb]
            good = ok[i, j] & ok[ii, jj]
            if di and dj:
                good &= ok[i, jj] & ok[ii, j]
            step = np.hypot(di, dj) * cm.resolution
            rows.append((i * w + j)[good])
            cols.append((ii * w + jj)[good])
            vals.append(step * mult[ii, jj][good])
    n = h * w
    return coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()


@pytest.mark.parametrize("weight", [0.0, COST_WEIGHT])
def test_astar_is_as_cheap_as_dijkstra(room, weight):
    cm = build_costmap(room, inflation_radius=0.8)
    rng = np.random.default_rng(3)
    graph = grid_graph(cm, weight)
    free = np.argwhere(cm.cost < INSCRIBED)
    for _ in range(4):
        a, b = free[rng.choice(len(free), 2, replace=False)]
        plan = astar(cm, cm.world_of(a), cm.world_of(b), cost_weight=weight)
        ref = dijkstra(graph, indices=a[0] * cm.shape[1] + a[1])[b[0] * cm.shape[1] + b[1]]
        assert plan.cost == pytest.approx(ref, rel=1e-9)
        assert np.all(cm.cost[plan.cells[:, 0], plan.cells[:, 1]] < INSCRIBED)
        steps = np.abs(np.diff(plan.cells, axis=0))
        assert steps.max() == 1 and np.all(steps.sum(axis=1) >= 1)
        if weight == 0.0:
            assert plan.length == pytest.approx(ref, rel=1e-9)


def test_cost_weight_keeps_away_from_obstacles(room):
    cm = build_costmap(room, inflation_radius=1.0, cost_scaling_factor=2.0)
    a, b = (0.5, 0.4), (5.5, 3.5)
    near = astar(cm, a, b, cost_weight=0.0)
    far = astar(cm, a, b, cost_weight=5.0)
    assert far.length >= near.length
    assert cm.distance_at(far.path).mean() > cm.distance_at(near.path).mean()


def test_walled_off_goal_raises():
    s = np.full((30, 40), FREE, np.int8)
    s[:, 20] = OCCUPIED
    cm = build_costmap(OccupancyMap(s, 0.05, (0.0, 0.0)), inflation_radius=0.3)
    with pytest.raises(NoPathError, match="clear the way"):
        astar(cm, (0.2, 0.7), (1.8, 0.7))
    with pytest.raises(NoPathError, match="inscribed radius"):
        astar(cm, (0.2, 0.7), (1.0, 0.7))


def test_path_length():
    assert path_length([[0, 0], [3, 4], [3, 5]]) == pytest.approx(6.0)


def test_stops_cover_every_reachable_pepper():
    rng = np.random.default_rng(7)
    win = WorkingWindow()
    path = np.array([[0.0, 0.0], [6.0, 0.0]])
    n = 200
    peppers = np.column_stack(
        [rng.uniform(-0.3, 6.3, n), rng.uniform(0.45, 0.65, n), rng.uniform(0.85, 1.07, n)]
    )
    route = picking_stops(path, peppers, win)
    reach = route.stop_of >= 0
    assert reach.sum() > 50 and (~reach).sum() > 0
    np.testing.assert_array_equal(route.unreachable, np.flatnonzero(~reach))
    assert np.all(np.diff(route.s) > 0)
    # each reachable pepper is in its stop's window, even with the stop 2 cm and 2 degrees off
    for dx, dy, dth in [(0, 0, 0), (0.02, 0, np.radians(2)), (-0.02, 0.0, -np.radians(2)),
                        (0.0, 0.02, np.radians(2)), (0.0, -0.02, -np.radians(2))]:  # fmt: skip
        for i in np.flatnonzero(reach):
            stop = route.stops[route.stop_of[i]] + (dx, dy, dth)
            assert win.holds(peppers_in_base(stop, peppers[i]))[0], (i, dx, dy, dth)
    # those left out are in no stop's window shrunk by the tolerance, anywhere on the path
    m = 0.02 + np.hypot(0.115, 0.64) * np.radians(2)
    shrunk = WorkingWindow(size=(0.23 - 2 * m, 0.18, 0.18 - 2 * m))
    anywhere = np.zeros(n, bool)
    for x in np.linspace(0.0, 6.0, 3001):
        anywhere |= shrunk.holds(peppers_in_base((x, 0.0, 0.0), peppers))
    np.testing.assert_array_equal(anywhere, reach)


def test_greedy_stop_count_is_minimal():
    """Peppers along x every 0.1 m: the greedy cover needs no more stops than the fewest that
    a brute force over stop positions finds."""
    win = WorkingWindow()
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    xs = np.array([0.30, 0.38, 0.50, 0.71, 0.80, 1.12, 1.20, 1.55])
    peppers = np.column_stack([xs, np.full(len(xs), 0.55), np.full(len(xs), 0.96)])
    route = picking_stops(path, peppers, win)
    assert np.all(route.stop_of >= 0)
    half = 0.5 * 0.23 - 0.02 - np.hypot(0.115, 0.64) * np.radians(2)
    grid = np.arange(0.0, 2.0, 0.002)
    covers = np.abs(xs[None, :] - grid[:, None]) <= half  # (G, N)
    best = len(xs)
    from itertools import combinations

    useful = np.unique(covers, axis=0)
    for k in range(1, len(xs) + 1):
        if any(np.all(useful[list(c)].any(axis=0)) for c in combinations(range(len(useful)), k)):
            best = k
            break
    assert len(route.stops) == best


def test_centred_stops_put_a_lone_pepper_at_the_windows_centre_and_groups_inside():
    """A lone pepper: its stop puts it at the window's centre along the row (the greedy's far
    end put it at the shrunk window's edge); a pair 10 cm apart: the stop half-way between."""
    win = WorkingWindow()
    path = np.array([[0.0, 0.0], [2.0, 0.0]])
    lone = np.array([[1.0, win.centre_B[1], win.centre_B[2]]])
    edge = picking_stops(path, lone, win, centred=False)
    mid = picking_stops(path, lone, win)
    assert mid.s[0] == pytest.approx(1.0 - win.centre_B[0], abs=1e-12)
    assert edge.s[0] > mid.s[0] + 0.05
    pair = np.array([[0.9, 0.55, 0.96], [1.0, 0.55, 0.96]])
    route = picking_stops(path, pair, win)
    assert len(route.s) == 1 and route.s[0] == pytest.approx(0.95, abs=1e-12)


def test_no_diagonal_step_between_two_blocked_cells():
    s = np.full((3, 3), FREE, np.int8)
    s[0, 1] = s[1, 0] = OCCUPIED
    s[0, 2] = s[2, 0] = OCCUPIED  # the only way from (0, 0) to (1, 1) is a cut corner
    tiny = DiffDriveSpec(length=0.01, width=0.01)
    cm = build_costmap(OccupancyMap(s, 0.1, (0.0, 0.0)), tiny, inflation_radius=0.01)
    with pytest.raises(NoPathError):
        astar(cm, (0.05, 0.05), (0.15, 0.15))
