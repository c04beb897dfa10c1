"""What the mobile platform's controller, the scorer and the views know of the greenhouse rows
(no PyBullet).

:class:`RowLayout` is the greenhouse's drawing: ``n_rows`` rows of pepper plants along x, each a
gutter on the floor with a rockwool block and a plant every ``plant_spacing``, steel posts in the
row line, two heating pipes beside each gutter, concrete paths between the rows and along the
outside ones, a headland at each end (the near one, 2 m deep, holds the robot's dock and the
clutter), and a plinth wall around it all. :func:`sample_row_scene` draws one seeded greenhouse
from it: the greenhouse scenario's plants (:func:`labkit.sim.greenhouse.layout.sample_scene`, ripe
red and yellow peppers and unripe green ones, turned to face a path), a crate and a trolley in the
near headland, and optionally people walking. Everything solid is a :class:`Solid` (a box or an
upright cylinder); the world (:mod:`labkit.sim.row.world`) builds them and the scorer rasterises
the ones the lidar's plane cuts (:func:`true_occupancy`).

Frames. World W: the floor is ``z = 0``, x along the rows (away from the near headland; the rows
start at ``x = 0``), y across them (row ``i`` on ``y = i * row_pitch``), z up. The robot's map
frame M is its pose at the dock when it starts mapping: the drawing puts the dock at
:attr:`RowLayout.dock`, the real one stands a few centimetres and a fraction of a degree off it
(:attr:`RowScene.dock`, seeded; the scorer uses it as ``pose_WM``). So the map's cells do not
line up with the walls by construction, as they would not in a real greenhouse.

>>> s = sample_row_scene(0, RowLayout(n_rows=2, row_length=3.0))
>>> s == sample_row_scene(0, RowLayout(n_rows=2, row_length=3.0)), len(s.plants)
(True, 12)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.mobile.lidar import DEFAULT_LIDAR
from labkit.mobile.se2 import inverse, points_to
from labkit.sim.greenhouse.layout import HangingPepper, Leaf, sample_scene

__all__ = [
    "RowLayout",
    "DEFAULT_ROWS",
    "Solid",
    "RowPlant",
    "Person",
    "RowScene",
    "sample_row_scene",
    "survey_route",
    "true_occupancy",
    "in_dock_frame",
    "drawing_outline",
    "drawing_in_map",
    "RIPE_COLOURS",
]

#: Pepper colours that are ripe (green ones are unripe and stay on the plant).
RIPE_COLOURS = ("red", "yellow")
#: Colours (RGBA) and lidar reflectivities of the greenhouse's materials.
CONCRETE = ((0.62, 0.61, 0.58, 1.0), 0.5)
ROCKWOOL = ((0.80, 0.74, 0.55, 1.0), 0.6)
GUTTER = ((0.85, 0.85, 0.87, 1.0), 0.7)
STEEL = ((0.55, 0.57, 0.60, 1.0), 0.4)
PIPE = ((0.80, 0.80, 0.82, 1.0), 0.6)
CRATE = ((0.08, 0.08, 0.09, 1.0), 0.05)  # black plastic: the lidar's dark surface
#: How far the real dock stands from the drawing's (m, m, rad; uniform, each way).
DOCK_ERROR = (0.04, 0.04, 0.015)
#: Points per cell side at which :func:`true_occupancy` samples a cell.
TRUTH_SUBSAMPLES = 4
#: A person's clothes: reflectivity drawn from this range (dark ones drop returns).
CLOTHES_REFLECTIVITY = (0.04, 0.6)
#: :func:`drawing_outline`'s spacing (m) of the points along the solids' faces.
OUTLINE_SPACING = 0.01
#: :func:`drawing_in_map`'s gates (m): a map cell pairs with the drawing only within the gate,
#: shrunk pass by pass (the first covers the dock's error, :data:`DOCK_ERROR`, across the
#: greenhouse), and the Gauss-Newton steps per gate.
REGISTRATION_GATES = (0.20, 0.12, 0.08, 0.06)
REGISTRATION_STEPS = 6
#: Fewer paired map cells than this and :func:`drawing_in_map` refuses (no drawing in the map).
MIN_REGISTRATION_PAIRS = 50


@dataclass(frozen=True)
class RowLayout:
    """The greenhouse's drawing (metres). See the module docstring for the frame."""

    n_rows: int = 3
    row_length: float = 6.0
    row_pitch: float = 1.6
    plant_spacing: float = 0.5
    #: Gutter (below the lidar's plane) and the rockwool block of each plant (cut by it).
    gutter_width: float = 0.30
    gutter_height: float = 0.18
    block_size: float = 0.15
    block_top: float = 0.32
    #: Plants' main stems rise from the block's top to this height.
    stem_top: float = 1.6
    #: Steel posts in the row line, every ``post_spacing`` from the row's start.
    post_spacing: float = 3.0
    post_size: float = 0.10
    post_height: float = 3.0
    #: Heating pipes: two per row, this far from the row's axis, at this height, of this radius.
    pipe_offset: float = 0.22
    pipe_height: float = 0.10
    pipe_radius: float = 0.025
    #: Headland depths: the near one (dock, clutter) and the far one (to cross between paths).
    headland: float = 2.0
    far_headland: float = 1.2
    wall_thickness: float = 0.10
    wall_height: float = 0.6

    def __post_init__(self):
        if self.n_rows < 1 or self.row_length < self.plant_spacing:
            raise ConfigurationError(
                f"a greenhouse needs at least one row at least one plant long, got "
                f"{self.n_rows} rows of {self.row_length} m"
            )

    @property
    def dock(self) -> tuple[float, float, float]:
        """The dock on the drawing, ``(x, y, theta)`` in W: the near end of the first path."""
        return (-0.5 * self.headland, float(self.path_y[0]), 0.0)

    def row_y(self, i) -> np.ndarray:
        return np.asarray(i, dtype=np.float64) * self.row_pitch

    @property
    def path_y(self) -> np.ndarray:
        """Centre lines of the ``n_rows + 1`` paths (the outside ones included)."""
        return (np.arange(self.n_rows + 1) - 0.5) * self.row_pitch

    @property
    def interior(self) -> tuple[float, float, float, float]:
        """``(x0, y0, x1, y1)``: the inner faces of the plinth wall."""
        half = 0.5 * self.gutter_width
        return (
            -self.headland,
            -self.row_pitch + half,
            self.row_length + self.far_headland,
            self.n_rows * self.row_pitch - half,
        )

    @property
    def plant_x(self) -> np.ndarray:
        n = int(np.floor(self.row_length / self.plant_spacing + 1e-9))
        return (np.arange(n) + 0.5) * self.plant_spacing

    @property
    def post_x(self) -> np.ndarray:
        return np.arange(0.0, self.row_length + 1e-9, self.post_spacing)


DEFAULT_ROWS = RowLayout()


@dataclass(frozen=True)
class Solid:
    """Something solid: a box (``size`` = half extents x, y) or an upright cylinder (``size`` =
    (radius, radius)), from ``z0`` to ``z1``, turned by ``yaw`` about z.

    ``kind`` names it (``wall``, ``block``, ``post``, ``pipe``, ``crate``, ``trolley`` ...);
    ``reflectivity`` is what the lidar sees of its surface.
    """

    kind: str
    shape: str
    centre: tuple[float, float]
    size: tuple[float, float]
    z0: float
    z1: float
    yaw: float = 0.0
    rgba: tuple[float, float, float, float] = CONCRETE[0]
    reflectivity: float = 0.5
    #: Lying cylinders (the pipes) run along x: ``size`` is then (half length, radius).
    lying: bool = False

    def cuts(self, z: float) -> bool:
        """Does the horizontal plane at height ``z`` cut it?"""
        return self.z0 <= z <= self.z1


@dataclass(frozen=True)
class RowPlant:
    """A pepper plant in a row: its main stem at ``(x, y)``, its peppers facing the path on
    ``side`` (+1: the path at larger y), in world coordinates."""

    row: int
    x: float
    y: float
    side: int
    peppers: tuple[HangingPepper, ...]
    leaves: tuple[Leaf, ...]

    @property
    def ripe(self) -> tuple[bool, ...]:
        return tuple(p.colour in RIPE_COLOURS for p in self.peppers)


@dataclass(frozen=True)
class Person:
    """Someone walking to and fro between ``a`` and ``b`` at ``speed`` (m/s), starting at the
    share ``phase`` of the way; a cylinder of ``radius`` and ``height``."""

    a: tuple[float, float]
    b: tuple[float, float]
    speed: float
    phase: float
    reflectivity: float
    radius: float = 0.22
    height: float = 1.75

    def position(self, t: float) -> np.ndarray:
        """Where the person is at time ``t`` (s)."""
        a, b = np.asarray(self.a), np.asarray(self.b)
        length = float(np.linalg.norm(b - a))
        s = (self.phase * length + self.speed * float(t)) % (2.0 * length)
        u = (s if s <= length else 2.0 * length - s) / length
        return a + u * (b - a)


@dataclass(frozen=True)
class RowScene:
    """One seeded greenhouse: its drawing, everything solid, the plants and the people."""

    layout: RowLayout
    seed: int
    solids: tuple[Solid, ...]
    plants: tuple[RowPlant, ...]
    people: tuple[Person, ...]
    #: The real dock in W, ``(x, y, theta)``: the drawing's (:attr:`RowLayout.dock`) plus the
    #: builder's error. The map frame M is the base's pose there (``pose_WM``).
    dock: tuple[float, float, float]

    @property
    def n_ripe(self) -> int:
        return sum(sum(p.ripe) for p in self.plants)


def _box(kind, cx, cy, hx, hy, z0, z1, material, yaw=0.0) -> Solid:
    rgba, refl = material
    return Solid(
        kind, "box", (float(cx), float(cy)), (float(hx), float(hy)), z0, z1, yaw, rgba, refl
    )


def _fixed_solids(L: RowLayout) -> list[Solid]:
    out = []
    x0, y0, x1, y1 = L.interior
    t = L.wall_thickness
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    hx, hy = 0.5 * (x1 - x0) + t, 0.5 * (y1 - y0)
    out += [
        _box("wall", cx, y0 - 0.5 * t, hx, 0.5 * t, 0.0, L.wall_height, CONCRETE),
        _box("wall", cx, y1 + 0.5 * t, hx, 0.5 * t, 0.0, L.wall_height, CONCRETE),
        _box("wall", x0 - 0.5 * t, cy, 0.5 * t, hy, 0.0, L.wall_height, CONCRETE),
        _box("wall", x1 + 0.5 * t, cy, 0.5 * t, hy, 0.0, L.wall_height, CONCRETE),
    ]
    half_len = 0.5 * L.row_length
    for i in range(L.n_rows):
        y = float(L.row_y(i))
        out.append(
            _box(
                "gutter", half_len, y, half_len, 0.5 * L.gutter_width, 0.0, L.gutter_height, GUTTER
            )
        )
        b = 0.5 * L.block_size
        out += [
            _box("block", x, y, b, b, L.gutter_height, L.block_top, ROCKWOOL) for x in L.plant_x
        ]
        p = 0.5 * L.post_size
        out += [_box("post", x, y, p, p, 0.0, L.post_height, STEEL) for x in L.post_x]
        for side in (-1.0, 1.0):
            z = L.pipe_height
            out.append(
                Solid(
                    "pipe", "cylinder", (half_len, y + side * L.pipe_offset),
                    (half_len, L.pipe_radius), z - L.pipe_radius, z + L.pipe_radius,
                    0.0, PIPE[0], PIPE[1], lying=True,
                )
            )  # fmt: skip
    return out


def _plant(seed: int, row: int, k: int, x: float, y: float, rng) -> RowPlant:
    """A greenhouse-scenario plant at ``(x, y)``, its peppers turned towards one path."""
    plant_seed = int(np.random.SeedSequence([seed, 7, row, k]).generate_state(1)[0])
    gs = sample_scene(plant_seed)
    side = int(rng.choice([-1, 1]))
    d = np.array([0.0, -side, 0.0])  # the gantry's depth axis: from the path towards the plant
    left = np.cross([0.0, 0.0, 1.0], d)
    base = np.array([x, y, 0.0])

    def place(p):
        o = np.asarray(p, dtype=np.float64) - [gs.plant_x, 0.0, 0.0]
        return tuple(float(v) for v in base + o[0] * d + o[1] * left + [0.0, 0.0, o[2]])

    heading = float(np.arctan2(d[1], d[0]))
    peppers = tuple(replace(p, branch=place(p.branch)) for p in gs.peppers)
    leaves = tuple(replace(lf, centre=place(lf.centre), yaw=lf.yaw + heading) for lf in gs.leaves)
    return RowPlant(row, float(x), float(y), side, peppers, leaves)


def _clutter(L: RowLayout, rng) -> list[Solid]:
    """A crate and a trolley against the near headland's back wall, apart, seeded."""
    x0, y0, _, y1 = L.interior
    crate_h = (0.25, 0.18)  # half extents: along y, along x
    trolley_h = (0.40, 0.17)
    for _ in range(100):
        yc = float(rng.uniform(y0 + 0.35, y1 - 0.35))
        yt = float(rng.uniform(y0 + 0.5, y1 - 0.5))
        if abs(yc - yt) > crate_h[0] + trolley_h[0] + 0.2:
            break
    else:  # pragma: no cover - a greenhouse this narrow has no room for both
        raise ConfigurationError("the near headland is too narrow for a crate and a trolley")
    gap = 0.05
    out = [
        _box("crate", x0 + gap + crate_h[1], yc, crate_h[1], crate_h[0], 0.0, 0.32, CRATE,
             yaw=float(rng.uniform(-0.1, 0.1))),
    ]  # fmt: skip
    tx = x0 + gap + trolley_h[1]
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            out.append(
                Solid(
                    "trolley", "cylinder",
                    (tx + sx * (trolley_h[1] - 0.02), yt + sy * (trolley_h[0] - 0.02)),
                    (0.015, 0.015), 0.0, 0.8, 0.0, STEEL[0], STEEL[1],
                )
            )  # fmt: skip
    out.append(_box("trolley", tx, yt, trolley_h[1], trolley_h[0], 0.8, 0.84, STEEL))
    return out


def sample_row_scene(seed: int, layout: RowLayout = DEFAULT_ROWS, people: int = 0) -> RowScene:
    """A seeded greenhouse of ``layout``: plants, clutter and ``people`` walking along the far
    headland (the same seed and arguments give the same scene)."""
    s = as_seed(seed)
    if people < 0:
        raise ConfigurationError(f"people must be >= 0, got {people}")
    rng = np.random.default_rng([s, 211])
    L = layout
    solids = _fixed_solids(L)
    plants = tuple(
        _plant(s, i, k, x, float(L.row_y(i)), rng)
        for i in range(L.n_rows)
        for k, x in enumerate(L.plant_x)
    )
    solids += _clutter(L, rng)
    e = rng.uniform(-1.0, 1.0, size=3) * DOCK_ERROR  # before the people: the same dock with any
    dock = tuple(float(v) for v in np.asarray(L.dock) + e)  # number of them (one map frame)
    x0, y0, x1, y1 = L.interior
    walkers = []
    for _ in range(people):
        x = x1 - 0.5 * L.far_headland + float(rng.uniform(-0.2, 0.2))
        walkers.append(
            Person(
                (x, y0 + 0.4), (x, y1 - 0.4), float(rng.uniform(0.5, 1.2)),
                float(rng.uniform(0, 1)), float(rng.uniform(*CLOTHES_REFLECTIVITY)),
            )
        )  # fmt: skip
    return RowScene(L, s, tuple(solids), plants, tuple(walkers), dock)


def survey_route(layout: RowLayout = DEFAULT_ROWS) -> np.ndarray:
    """Waypoints ``(K, 2)`` of the mapping drive in W, from the drawing: from the dock down the
    first path, across the far headland, back up the next path, and so on through every path
    (a serpentine). :func:`in_dock_frame` turns them into the map frame."""
    L = layout
    near, far = -0.5 * L.headland, L.row_length + 0.5 * L.far_headland
    pts = []
    for i, y in enumerate(L.path_y):
        ends = (near, far) if i % 2 == 0 else (far, near)
        pts += [(ends[0], y), (ends[1], y)]
    return np.asarray(pts[1:], dtype=np.float64)  # the first is the dock itself


def in_dock_frame(points_W, layout: RowLayout = DEFAULT_ROWS) -> np.ndarray:
    """Points of the drawing ``(..., 2)`` in the frame of the drawing's dock: where the robot,
    which takes its dock for the drawing's, believes they are in its map frame."""
    return points_to(inverse(layout.dock), points_W)


def drawing_outline(
    layout: RowLayout = DEFAULT_ROWS, z: float = DEFAULT_LIDAR.height,
    spacing: float = OUTLINE_SPACING,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The drawing's fixed solids cut by the plane at height ``z`` (the walls' inner faces, the
    rockwool blocks, the posts; no clutter, no people: the drawing does not hold them), as
    points ``(N, 2)`` every ``spacing`` along their faces in W and each face's outward normal
    ``(N, 2)``: what :func:`drawing_in_map` matches the map against.

    >>> p, n = drawing_outline(RowLayout(n_rows=1, row_length=1.0))
    >>> p.shape == n.shape, bool(np.allclose(np.linalg.norm(n, axis=1), 1.0))
    (True, True)
    """
    x0, y0, x1, y1 = layout.interior
    pts, nrm = [], []

    def face(a, b, n):
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        k = max(int(np.ceil(np.linalg.norm(b - a) / spacing)), 1)
        t = (np.arange(k) + 0.5) / k
        pts.append(a + t[:, None] * (b - a))
        nrm.append(np.broadcast_to(np.asarray(n, dtype=np.float64), (k, 2)))

    # the plinth wall: its inner faces only (the lidar never sees the outer ones)
    face((x0, y0), (x1, y0), (0.0, 1.0))
    face((x0, y1), (x1, y1), (0.0, -1.0))
    face((x0, y0), (x0, y1), (1.0, 0.0))
    face((x1, y0), (x1, y1), (-1.0, 0.0))
    for s in _fixed_solids(layout):
        if s.kind == "wall" or s.shape != "box" or not s.cuts(z):
            continue
        (cx, cy), (hx, hy) = s.centre, s.size
        face((cx - hx, cy - hy), (cx + hx, cy - hy), (0.0, -1.0))
        face((cx - hx, cy + hy), (cx + hx, cy + hy), (0.0, 1.0))
        face((cx - hx, cy - hy), (cx - hx, cy + hy), (-1.0, 0.0))
        face((cx + hx, cy - hy), (cx + hx, cy + hy), (1.0, 0.0))
    return np.concatenate(pts), np.concatenate(nrm)


def drawing_in_map(m, layout: RowLayout = DEFAULT_ROWS, guess_MW=None) -> np.ndarray:
    r"""Where the greenhouse's drawing lies in the robot's map: ``pose_MW`` (x, y, theta), the
    pose of the drawing's frame W in the map frame M, found by matching the drawing's outline
    (:func:`drawing_outline`) to the map's occupied cells.

    The robot's map frame is its real dock, a few centimetres and a fraction of a degree off
    the drawing's (:data:`DOCK_ERROR`); taking one for the other (:func:`in_dock_frame`) puts
    the working lines up to 8 cm off the rows at their far end. An operator hands the robot the
    drawing; the robot places it in its own map, as one registers a site plan to a SLAM map:
    point-to-line ICP (Censi 2008; Chen & Medioni 1991) from ``guess_MW`` (default: the dock
    on the drawing, ``inverse(layout.dock)``), each occupied cell's centre :math:`m_i` paired
    with the nearest outline point :math:`p_i` (normal :math:`n_i`) within a gate
    (:data:`REGISTRATION_GATES`, shrinking), the pose that minimises

    .. math:: \sum_i \big(n_i \cdot (T_{WM}\, m_i - p_i)\big)^2

    by Gauss-Newton steps. The map's clutter (crate, trolley, people) has no outline near it
    beyond the gate and drops out; cells against the wall pair with the wall.

    Parameters
    ----------
    m : OccupancyMap
        The robot's map (frame M).
    layout : RowLayout
        The drawing.
    guess_MW : (3,), optional

    Returns
    -------
    numpy.ndarray
        ``pose_MW`` (3,).

    Raises
    ------
    ConfigurationError
        If fewer than :data:`MIN_REGISTRATION_PAIRS` map cells lie near the drawing (a map of
        another greenhouse, or an empty one).
    """
    from scipy.spatial import cKDTree

    pts_W, nrm_W = drawing_outline(layout)
    tree = cKDTree(pts_W)
    cells_M = m.centres()[m.occupied]
    T_WM = inverse(layout.dock) if guess_MW is None else np.asarray(guess_MW, dtype=np.float64)
    T_WM = inverse(T_WM)
    n_pairs = 0
    for gate in REGISTRATION_GATES:
        for _ in range(REGISTRATION_STEPS):
            q = points_to(T_WM, cells_M)
            d, k = tree.query(q, distance_upper_bound=gate)
            ok = np.isfinite(d)
            n_pairs = int(ok.sum())
            if n_pairs < MIN_REGISTRATION_PAIRS:
                raise ConfigurationError(
                    f"only {n_pairs} of the map's {len(cells_M)} occupied cells lie within "
                    f"{gate} m of the drawing's solids; is the map of this greenhouse "
                    f"({layout.n_rows} rows of {layout.row_length} m)?"
                )
            p, n, qq = pts_W[k[ok]], nrm_W[k[ok]], q[ok]
            # residual n . (q - p); a step (dx, dy, dth) turns q about T_WM's origin c by dth
            # and shifts it by (dx, dy): dq/dth = (-(q_y - c_y), q_x - c_x)
            c = T_WM[:2]
            r = np.einsum("ij,ij->i", n, qq - p)
            J = np.column_stack([n, n[:, 1] * (qq[:, 0] - c[0]) - n[:, 0] * (qq[:, 1] - c[1])])
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            T_WM = np.array([c[0] + step[0], c[1] + step[1], T_WM[2] + step[2]])
            if np.hypot(*step[:2]) < 1e-5 and abs(step[2]) < 1e-6:
                break
    return inverse(T_WM)


def true_occupancy(
    scene: RowScene, origin, shape, resolution: float = 0.05, z: float = DEFAULT_LIDAR.height,
    t: float | None = None, pose_WM=None,
) -> np.ndarray:  # fmt: skip
    """The ground truth of a map: which cells ``(H, W)`` something solid overlaps in the plane at
    height ``z`` (the lidar's); people count where they stand at time ``t`` (not at all if ``t``
    is None). The grid lies in frame M, at ``pose_WM`` in W (default: the scene's real dock,
    the map frame of :mod:`.runs`). A cell counts if any of the :data:`TRUTH_SUBSAMPLES`
    squared points spread over it lies inside (so a trolley's 3 cm leg marks its cell).
    Scoring only: the robot never sees it.
    """
    h, w = int(shape[0]), int(shape[1])
    k = TRUTH_SUBSAMPLES
    sub = (np.arange(k) + 0.5) / k * resolution
    x = origin[0] + (np.arange(w)[:, None] * resolution + sub[None, :]).reshape(-1)
    y = origin[1] + (np.arange(h)[:, None] * resolution + sub[None, :]).reshape(-1)
    XY = points_to(scene.dock if pose_WM is None else pose_WM, np.stack(np.meshgrid(x, y), -1))
    X, Y = XY[..., 0], XY[..., 1]
    occ = np.zeros(X.shape, dtype=bool)
    solids = [s for s in scene.solids if s.cuts(z)]
    if t is not None:
        for p in scene.people:
            c = p.position(t)
            solids.append(
                Solid("person", "cylinder", tuple(c), (p.radius, p.radius), 0.0, p.height)
            )
    for s in solids:
        dx, dy = X - s.centre[0], Y - s.centre[1]
        if s.shape == "box" or s.lying:
            c, sn = np.cos(s.yaw), np.sin(s.yaw)
            u, v = c * dx + sn * dy, -sn * dx + c * dy
            occ |= (np.abs(u) <= s.size[0]) & (np.abs(v) <= s.size[1])
        else:
            occ |= dx * dx + dy * dy <= s.size[0] ** 2
    return occ.reshape(h, k, w, k).any(axis=(1, 3))
