"""A* on the full greenhouse's costmap against scipy's Dijkstra on the same grid graph.

    python benchmarks/planning.py            # the 3-row greenhouse of seed 0, 5 cm cells

The map is the true occupancy of the lidar's plane (the scorer's, standing in for a mapping
run's map: this times the planner, not the map); the start is the dock, the goal the far end of
the last path. Dijkstra (``scipy.sparse.csgraph.dijkstra``, compiled, from the start to every
cell) is the reference for the cost; the graph's construction is timed apart.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def grid_graph(cm, weight):
    from scipy.sparse import coo_matrix

    from labkit.mobile.costmap import INSCRIBED

    h, w = cm.shape
    ok = cm.cost < INSCRIBED
    mult = 1.0 + weight * cm.cost.astype(float) / 252.0
    rows, cols, vals = [], [], []
    i0, j0 = np.mgrid[0:h, 0:w]
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if not (di or dj):
                continue
            ii, jj = i0 + di, j0 + dj
            inb = (ii >= 0) & (ii < h) & (jj >= 0) & (jj < w)
            i, j, ii, jj = i0[inb], j0[inb], ii[inb], jj[inb]
            good = ok[i, j] & ok[ii, jj]
            if di and dj:
                good &= ok[i, jj] & ok[ii, j]
            rows.append((i * w + j)[good])
            cols.append((ii * w + jj)[good])
            vals.append(np.hypot(di, dj) * cm.resolution * mult[ii, jj][good])
    n = h * w
    rc = (np.concatenate(rows), np.concatenate(cols))
    return coo_matrix((np.concatenate(vals), rc), shape=(n, n)).tocsr()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolution", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args(argv)

    from scipy.sparse.csgraph import dijkstra

    from labkit.mobile.costmap import build_costmap
    from labkit.mobile.grid import FREE, OCCUPIED, OccupancyMap
    from labkit.mobile.plan import COST_WEIGHT, astar
    from labkit.sim.row.layout import sample_row_scene, true_occupancy

    scene = sample_row_scene(a.seed)
    L = scene.layout
    x0, y0, x1, y1 = L.interior
    pad = 0.3
    origin = (x0 - pad, y0 - pad)
    res = a.resolution
    shape = (int(np.ceil((y1 - y0 + 2 * pad) / res)), int(np.ceil((x1 - x0 + 2 * pad) / res)))
    occ = true_occupancy(scene, origin, shape, res, pose_WM=(0.0, 0.0, 0.0))
    m = OccupancyMap(np.where(occ, OCCUPIED, FREE).astype(np.int8), res, origin)
    cm = build_costmap(m)
    start = np.asarray(L.dock[:2])
    goal = np.array([L.row_length + 0.5 * L.far_headland, L.path_y[-1]])

    t_astar = []
    for _ in range(a.repeats):
        t = time.perf_counter()
        plan = astar(cm, start, goal)
        t_astar.append(time.perf_counter() - t)
    t = time.perf_counter()
    graph = grid_graph(cm, COST_WEIGHT)
    t_graph = time.perf_counter() - t
    s_cell, g_cell = cm.cells_of(start), cm.cells_of(goal)
    w = cm.shape[1]
    t_dij = []
    for _ in range(a.repeats):
        t = time.perf_counter()
        d = dijkstra(graph, indices=int(s_cell[0] * w + s_cell[1]))
        t_dij.append(time.perf_counter() - t)
    ref = float(d[g_cell[0] * w + g_cell[1]])
    print(f"costmap {cm.shape[0]} x {cm.shape[1]} cells at {res} m, {plan.length:.2f} m path")
    print(
        f"A*: {1e3 * np.median(t_astar):.0f} ms median, {plan.expanded} cells closed, "
        f"cost {plan.cost:.6f}"
    )
    print(
        f"scipy dijkstra (every cell): {1e3 * np.median(t_dij):.0f} ms median "
        f"(+ {1e3 * t_graph:.0f} ms to build the graph), cost {ref:.6f}"
    )
    print(f"costs agree: {abs(plan.cost - ref) <= 1e-9 * ref}")


if __name__ == "__main__":
    main()
