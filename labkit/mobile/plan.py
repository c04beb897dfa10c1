r"""Global planning on the costmap: A*, and the stops along a row from which the arm reaches
every ripe pepper (written by the kit to teach it).

**A*** (Hart, Nilsson & Raphael 1968) searches the costmap's cells (:mod:`.costmap`),
8-connected, for the path of least cost from the start cell to the goal cell. A step from cell
:math:`u` to a neighbour :math:`v` costs its length times a penalty for :math:`v`'s inflation,

.. math::

    w(u, v) = \ell(u, v)\left(1 + \lambda \frac{c(v)}{252}\right), \qquad
    \ell \in \{r, \sqrt2\, r\}, \qquad
    h(v) = r\left(\max(|\Delta i|, |\Delta j|) + (\sqrt2 - 1)\min(|\Delta i|, |\Delta j|)\right)

(:math:`r` the resolution, :math:`\lambda` = ``cost_weight``, :math:`c` Nav2's cost). Cells of
cost :data:`~.costmap.INSCRIBED` or more (and unknown ones) are not entered, and a diagonal step
does not cut a blocked corner. The octile distance :math:`h` never overestimates (each step costs
at least its length), so A* returns a path as cheap as Dijkstra's.

**Stops** (section 3.2: the arm reaches a window of 230 mm horizontally, 180 mm vertically and
180 mm in depth while the wheels are still). Along a row's path, each pepper the picker has
*sensed* (its cameras' positions, not the truth) is covered by the stops whose window holds it:
an interval of the path's arc length. :func:`picking_stops` stabs every interval with as few
stops as the greedy rule allows (sort by the interval's end, stop there, drop what it covers:
optimal for intervals), after shrinking the window by what the follower's stop tolerance can
move it.

>>> import numpy as np
>>> from labkit.mobile.grid import FREE, OccupancyMap
>>> from labkit.mobile.costmap import build_costmap
>>> free = OccupancyMap(np.full((20, 20), FREE, np.int8), 0.1, (0.0, 0.0))
>>> p = astar(build_costmap(free), (0.05, 0.05), (1.05, 0.55))
>>> bool(abs(p.length - 0.1 * (5 * np.sqrt(2) + 5)) < 1e-9)
True
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError, NoPathError, ShapeError
from labkit.mobile.costmap import INSCRIBED, MAX_INFLATED, NO_INFORMATION, Costmap
from labkit.mobile.se2 import inverse, points_to

__all__ = [
    "Plan",
    "astar",
    "path_length",
    "WorkingWindow",
    "DEFAULT_WINDOW",
    "StopRoute",
    "picking_stops",
    "peppers_in_base",
    "COST_WEIGHT",
    "STOP_TOLERANCE",
]

#: Weight of the inflation cost against length (lambda above; Nav2's Smac uses a cost penalty
#: of the same kind).
COST_WEIGHT = 2.0
#: What the path follower's stop may be off: position (m) and heading (rad).
STOP_TOLERANCE = (0.02, np.radians(2.0))
SQRT2 = float(np.sqrt(2.0))
#: The 8 neighbours (d_row, d_col) and their step lengths in cells.
MOVES = tuple(
    (di, dj, SQRT2 if di and dj else 1.0) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj
)


@dataclass(frozen=True)
class Plan:
    """A planned path: ``path`` ``(N, 2)`` in the map frame (from the start to the goal point),
    through the cell centres ``cells`` ``(N, 2)`` (row, column); ``cost`` the search's objective
    (m, inflation-weighted), ``expanded`` how many cells A* closed."""

    path: np.ndarray
    cells: np.ndarray
    cost: float
    expanded: int

    @property
    def length(self) -> float:
        return path_length(self.path)


def path_length(path) -> float:
    """Length (m) of a polyline ``(N, 2)``."""
    p = np.asarray(path, dtype=np.float64)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _passable(cm: Costmap, allow_unknown: bool) -> np.ndarray:
    ok = cm.cost < INSCRIBED
    if allow_unknown:
        ok |= cm.cost == NO_INFORMATION
    return ok


def astar(
    cm: Costmap, start, goal, cost_weight: float = COST_WEIGHT, allow_unknown: bool = False
) -> Plan:
    """The least-cost 8-connected path from map point ``start`` to ``goal`` (see the module).

    Raises
    ------
    NoPathError
        If the start or goal cell is outside the map or too near an obstacle, or no path joins
        them.
    """
    if cost_weight < 0:
        raise ConfigurationError(f"cost_weight must be >= 0, got {cost_weight}")
    s_xy, g_xy = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    ok = _passable(cm, allow_unknown)
    h, w = cm.shape
    ends = []
    for name, xy in (("start", s_xy), ("goal", g_xy)):
        c = cm.cells_of(xy)
        if not cm.inside(c) or not ok[c[0], c[1]]:
            raise NoPathError(
                f"the {name} {np.round(xy, 3).tolist()} m is outside the map or within the "
                f"base's inscribed radius ({cm.inscribed_radius} m) of an obstacle; move it into "
                "free space (or pass allow_unknown=True for unknown cells)"
            )
        ends.append(int(c[0]) * w + int(c[1]))
    s, g = ends
    passable = ok.reshape(-1).tolist()
    mult = (1.0 + cost_weight * cm.cost.reshape(-1).astype(np.float64) / MAX_INFLATED).tolist()
    res = cm.resolution
    gi, gj = divmod(g, w)
    k_diag = SQRT2 - 1.0

    def heuristic(i, j):
        a, b = abs(i - gi), abs(j - gj)
        return res * (max(a, b) + k_diag * min(a, b))

    dist = {s: 0.0}
    parent = {s: -1}
    closed = set()
    heap = [(heuristic(*divmod(s, w)), s)]
    while heap:
        _, u = heapq.heappop(heap)
        if u in closed:
            continue
        if u == g:
            break
        closed.add(u)
        i, j = divmod(u, w)
        du = dist[u]
        for di, dj, step in MOVES:
            ii, jj = i + di, j + dj
            if not (0 <= ii < h and 0 <= jj < w):
                continue
            v = ii * w + jj
            if not passable[v] or v in closed:
                continue
            if di and dj and not (passable[i * w + jj] and passable[ii * w + j]):
                continue  # no cutting a blocked corner
            nd = du + res * step * mult[v]
            if nd < dist.get(v, np.inf):
                dist[v] = nd
                parent[v] = u
                heapq.heappush(heap, (nd + heuristic(ii, jj), v))
    if g not in dist:
        raise NoPathError(
            f"no collision-free path from {np.round(s_xy, 3).tolist()} to "
            f"{np.round(g_xy, 3).tolist()} m on the costmap; clear the way (a door, a crate), "
            "pick another goal, or check the map's unknown cells"
        )
    chain = [g]
    while parent[chain[-1]] >= 0:
        chain.append(parent[chain[-1]])
    flat = np.asarray(chain[::-1], dtype=np.int64)
    cells = np.stack([flat // w, flat % w], axis=-1)
    path = cm.world_of(cells)
    path[0], path[-1] = s_xy, g_xy
    return Plan(path, cells, float(dist[g]), len(closed))


@dataclass(frozen=True)
class WorkingWindow:
    """The arm's working window with the wheels still (section 3.2), in the base frame B: the
    stem points (where the pruner cuts) the blade reaches at the end of its 80 mm stroke.

    ``size`` = (horizontal along x, vertical along z, depth along y) in metres: section 3.2's
    230 x 180 x 180 mm. ``centre_B`` = its centre (x, y, z), from the greenhouse scenario's
    gantry (:class:`labkit.sim.greenhouse.layout.GreenhouseLayout`) mounted on the base's left
    (+y) side as :mod:`labkit.sim.row.world` draws it: the gantry frame's origin 0.30 m left of
    the base's centre line (its cameras just past the 550 mm base's side), the blade reaching
    depths 0.16-0.34 m from it (0.30 + 0.25 = 0.55 m in B) and heights 0.87-1.05 m (0.96 m).
    The paper gives the window's size, not where it sits on its 1000 x 550 x 1400 mm robot: the
    centre is the kit's assumption (:func:`labkit.sim.row.picking.window_from_greenhouse`
    derives it, and a test holds the two equal).
    """

    size: tuple[float, float, float] = (0.23, 0.18, 0.18)
    centre_B: tuple[float, float, float] = (0.0, 0.55, 0.96)

    def holds(self, points_B) -> np.ndarray:
        """Which points ``(..., 3)`` in the base frame lie inside the window."""
        p = np.asarray(points_B, dtype=np.float64)
        h, v, d = self.size
        c = self.centre_B
        return (
            (np.abs(p[..., 0] - c[0]) <= 0.5 * h + 1e-12)
            & (np.abs(p[..., 1] - c[1]) <= 0.5 * d + 1e-12)
            & (np.abs(p[..., 2] - c[2]) <= 0.5 * v + 1e-12)
        )


DEFAULT_WINDOW = WorkingWindow()


@dataclass(frozen=True)
class StopRoute:
    """Stops along a path: ``stops`` ``(K, 3)`` poses (x, y, theta) in the map frame in driving
    order, ``s`` their arc lengths (m); ``stop_of[i]`` the stop whose window holds pepper ``i``
    (-1: none can, from this path); ``unreachable`` those peppers' indices."""

    stops: np.ndarray
    s: np.ndarray
    stop_of: np.ndarray
    unreachable: np.ndarray


def _project(path: np.ndarray, pts: np.ndarray):
    """Arc length, signed lateral offset (left +) and segment index of points on a polyline."""
    a, b = path[:-1], path[1:]
    e = b - a
    seg_len = np.linalg.norm(e, axis=1)
    if np.any(seg_len <= 0):
        raise ShapeError("the path has repeated points; drop them before planning stops")
    u = e / seg_len[:, None]
    rel = pts[:, None, :] - a[None]  # (N, S, 2)
    t = np.clip(np.einsum("nsk,sk->ns", rel, u), 0.0, seg_len[None])
    foot = a[None] + t[..., None] * u[None]
    k = np.argmin(np.linalg.norm(pts[:, None, :] - foot, axis=-1), axis=1)
    n = np.arange(len(pts))
    s0 = np.concatenate([[0.0], np.cumsum(seg_len)])
    along = np.einsum("nk,nk->n", rel[n, k], u[k])  # unclipped: beyond the ends too
    lateral = u[k, 0] * rel[n, k, 1] - u[k, 1] * rel[n, k, 0]
    return s0[k] + along, lateral, s0, u


def picking_stops(
    path,
    peppers,
    window: WorkingWindow = DEFAULT_WINDOW,
    tolerance: tuple[float, float] = STOP_TOLERANCE,
    centred: bool = True,
) -> StopRoute:
    """Stops along ``path`` ``(K, 2)`` (the base's heading along it) so that every pepper in
    ``peppers`` ``(N, 3)`` (map frame, as the picker sensed them) that can be in the window at
    some stop is in it at one of them, even when the stop is ``tolerance`` = (m, rad) off.

    The path's segments should be straight along the row (a row's path is): the window's
    interval of each pepper is taken along the segment nearest it. The stops are the greedy
    cover of these intervals (sorted by their far ends, a stop at the first uncovered far end
    covers every interval through it: the fewest stops); with ``centred`` each stop then moves
    to the middle of the interval its peppers share, so they sit as deep inside the window as
    that stop allows (a lone pepper at the window's centre) rather than at its edge, where the
    gantry's reach and the cameras' view of the stem are at their worst. The stops stay in
    order and as few: the next stop's peppers all begin after this one's far end.
    """
    p = np.asarray(path, dtype=np.float64)
    q = np.asarray(peppers, dtype=np.float64).reshape(-1, 3)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ShapeError(f"expected a path of shape (K >= 2, 2), got {p.shape}")
    tol_xy, tol_th = tolerance
    h, v, d = window.size
    cx, cy, cz = window.centre_B
    s_p, lat, s0, u = _project(p, q[:, :2])
    # the window shrunk by what a stop off by (tol_xy, tol_th) moves a point near its centre
    lever = float(np.hypot(abs(cx) + 0.5 * h, abs(cy) + 0.5 * d))
    half_h = 0.5 * h - tol_xy - lever * tol_th
    half_d = 0.5 * d - tol_xy - lever * tol_th
    if half_h <= 0 or half_d <= 0:
        raise ConfigurationError(
            f"a stop tolerance of {tolerance} leaves no window of {window.size}; tighten it"
        )
    lo = np.maximum(s_p - cx - half_h, 0.0)
    hi = np.minimum(s_p - cx + half_h, s0[-1])
    ok = (np.abs(lat - cy) <= half_d) & (np.abs(q[:, 2] - cz) <= 0.5 * v) & (lo <= hi)
    stop_of = np.full(len(q), -1, dtype=np.int64)
    stops_s: list[float] = []
    for i in np.argsort(np.where(ok, hi, np.inf), kind="stable"):
        if not ok[i] or stop_of[i] >= 0:
            continue
        s = float(hi[i])
        covered = ok & (stop_of < 0) & (lo <= s) & (hi >= s)
        if centred:  # the middle of the interval all its peppers share (s is its far end)
            s = 0.5 * (float(lo[covered].max()) + s)
        stop_of[covered] = len(stops_s)
        stops_s.append(s)
    s_arr = np.asarray(stops_s)
    k = np.clip(np.searchsorted(s0, s_arr, side="right") - 1, 0, len(u) - 1)
    xy = p[k] + (s_arr - s0[k])[:, None] * u[k]
    theta = np.arctan2(u[k, 1], u[k, 0])
    stops = np.column_stack([xy, theta]) if len(s_arr) else np.zeros((0, 3))
    return StopRoute(stops, s_arr, stop_of, np.flatnonzero(~ok))


def peppers_in_base(stop, peppers) -> np.ndarray:
    """Peppers ``(N, 3)`` in the map frame, in the base frame of a ``stop`` (x, y, theta)."""
    q = np.asarray(peppers, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([points_to(inverse(stop), q[:, :2]), q[:, 2]])
