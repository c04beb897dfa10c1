r"""The log-odds occupancy grid, and maps in ROS map_server's format (written by the kit to teach
it).

The mapper (:mod:`labkit.mobile.mapping`) lays each scan into a :class:`LogOddsGrid` from the
pose it estimated: the cells a beam passed through are a little more likely free, the cell it
ended in a little more likely occupied. Each cell keeps the log odds of being occupied,

.. math::

    l = \log\frac{p}{1 - p}, \qquad
    l_t = l_{t-1} + \underbrace{\log\frac{p(m \mid z_t)}{1 - p(m \mid z_t)}}_{l_\text{occ} > 0
    \text{ or } l_\text{free} < 0} - l_0, \qquad
    p = 1 - \frac{1}{1 + e^{l}}

so evidence *adds* (probabilities would not: adding them is the classic mistake), the prior
:math:`l_0 = 0` is "unknown" (:math:`p = 0.5`), and :math:`l` is clamped so a cell can change its
mind when the world does. Each scan updates a cell at most once.

:class:`OccupancyMap` is the finished, three-state map (free, occupied, unknown) that a robot
saves and localises in. :func:`save_map` and :func:`load_map` read and write it as ROS's
``map_server`` does: a binary PGM image (``map.pgm``; the top row of the image is the largest y,
free 254, occupied 0, unknown 205, as ``map_saver`` writes them) and a YAML file
(``map.yaml``: ``image``, ``resolution``, ``origin`` = the pose of the lower-left pixel's corner,
``negate``, ``occupied_thresh``, ``free_thresh``, ``mode``). Cell ``(i, j)`` of the arrays here
is row ``i`` (y) and column ``j`` (x), row 0 at the bottom (the smallest y).

References
----------
Thrun, Burgard & Fox, *Probabilistic Robotics*, chapter 9 (occupancy grid mapping, table 9.1).
ROS ``map_server`` documentation (the map format): http://wiki.ros.org/map_server

>>> g = LogOddsGrid(origin=(0.0, 0.0), shape=(4, 4), resolution=0.5)
>>> for _ in range(4):  # four scans saw the same: a hit at (1, 2), passes through (1, 0), (1, 1)
...     g.update_cells(hits=[(1, 2)], free=[(1, 0), (1, 1)])
>>> g.to_map().state[1].tolist()
[0, 0, 100, -1]
>>> g.update_cells(hits=[(1, 2)], free=[(1, 0)])  # once more: still one update per cell per scan
>>> round(float(g.log_odds[1, 2]), 3) == round(5 * L_OCC, 3)
True
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from labkit.errors import ConfigurationError, ShapeError

__all__ = [
    "LogOddsGrid",
    "OccupancyMap",
    "save_map",
    "load_map",
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "L_OCC",
    "L_FREE",
    "L_CLAMP",
]

#: Cell states of :class:`OccupancyMap` (those of ROS's ``nav_msgs/OccupancyGrid``).
FREE, OCCUPIED, UNKNOWN = 0, 100, -1
#: Log-odds added for a hit and for a pass (p = 0.7 and p = 0.4), and the clamp.
L_OCC = float(np.log(0.7 / 0.3))
L_FREE = float(np.log(0.4 / 0.6))
L_CLAMP = 8.0
#: ROS map_server's defaults, and the pixel values map_saver writes.
OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196
PGM_FREE, PGM_OCCUPIED, PGM_UNKNOWN = 254, 0, 205
#: Fractional bits of the beams' end points when drawn (OpenCV's ``shift``).
_LINE_SHIFT = 4


@dataclass(frozen=True)
class OccupancyMap:
    """A three-state map: ``state[i, j]`` in {FREE, OCCUPIED, UNKNOWN}, row i = y, column j = x.

    ``origin`` is the world position of the corner of cell ``(0, 0)`` (its lower-left corner),
    as ROS's ``origin`` (this kit's maps have yaw 0).
    """

    state: np.ndarray
    resolution: float
    origin: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return self.state.shape

    @property
    def occupied(self) -> np.ndarray:
        return self.state == OCCUPIED

    @property
    def free(self) -> np.ndarray:
        return self.state == FREE

    def cells_of(self, points) -> np.ndarray:
        """Integer cell ``(row, column)`` of world points ``(..., 2)`` (may lie outside)."""
        return _cells_of(points, self.origin, self.resolution)

    def centres(self) -> np.ndarray:
        """World position of every cell's centre, ``(H, W, 2)``."""
        return _centres(self.shape, self.origin, self.resolution)


def _cells_of(points, origin, resolution) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    col = np.floor((p[..., 0] - origin[0]) / resolution).astype(np.int64)
    row = np.floor((p[..., 1] - origin[1]) / resolution).astype(np.int64)
    return np.stack([row, col], axis=-1)


def _centres(shape, origin, resolution) -> np.ndarray:
    h, w = shape
    x = origin[0] + (np.arange(w) + 0.5) * resolution
    y = origin[1] + (np.arange(h) + 0.5) * resolution
    return np.stack(np.meshgrid(x, y), axis=-1)


class LogOddsGrid:
    """The mapper's grid: log odds of occupancy per cell, all 0 (unknown) to begin with.

    Parameters
    ----------
    origin : (float, float)
        World position of cell (0, 0)'s lower-left corner (m).
    shape : (int, int)
        Rows (y) and columns (x).
    resolution : float
        Cell size (m).
    """

    def __init__(self, origin, shape, resolution: float = 0.05):
        if resolution <= 0 or len(shape) != 2 or min(shape) < 1:
            raise ConfigurationError(
                f"a grid needs a positive resolution and a (rows, columns) shape, got "
                f"{resolution} and {shape}"
            )
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.log_odds = np.zeros(tuple(int(s) for s in shape), dtype=np.float64)
        self._scratch: np.ndarray | None = None  # the beams of one scan, drawn

    @property
    def shape(self) -> tuple[int, int]:
        return self.log_odds.shape

    def probabilities(self) -> np.ndarray:
        """``p(occupied)`` per cell, :math:`1 - 1 / (1 + e^l)`."""
        return 1.0 - 1.0 / (1.0 + np.exp(self.log_odds))

    def _flat(self, cells) -> np.ndarray:
        """Flat indices of the cells ``(..., 2)`` inside the grid."""
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        h, w = self.shape
        ok = (c[:, 0] >= 0) & (c[:, 0] < h) & (c[:, 1] >= 0) & (c[:, 1] < w)
        return c[ok, 0] * w + c[ok, 1]

    def update_cells(self, hits, free) -> None:
        """Add :data:`L_OCC` once to each hit cell and :data:`L_FREE` once to each free cell that
        was not also hit (cells ``(row, column)``; those outside the grid are ignored)."""
        flat = self.log_odds.reshape(-1)
        is_hit = np.zeros(flat.shape, dtype=bool)
        is_hit[self._flat(hits)] = True
        is_free = np.zeros(flat.shape, dtype=bool)
        is_free[self._flat(free)] = True
        is_free &= ~is_hit
        flat[is_hit] += L_OCC
        flat[is_free] += L_FREE
        np.clip(flat, -L_CLAMP, L_CLAMP, out=flat)

    def insert_scan(
        self, pose_WL, ranges, angles, max_range: float = 8.0, behind: float = 0.0
    ) -> None:
        """Lay one scan into the grid from the lidar's pose ``pose_WL`` (x, y, theta).

        Each return nearer than ``max_range`` marks the cell ``behind`` metres beyond it hit and
        the cells its beam crosses on the way, up to half a cell short of the return, free (a
        Bresenham line per beam, :func:`cv2.polylines` at a sixteenth of a cell: each cell it
        marks is one the beam passes through). Beams with no return (``inf``) say nothing: a
        dropout on a dark surface is not free space.
        """
        r = np.asarray(ranges, dtype=np.float64)
        a = np.asarray(angles, dtype=np.float64)
        if r.shape != a.shape or r.ndim != 1:
            raise ShapeError(f"ranges and angles must be one (N,) shape, got {r.shape}, {a.shape}")
        ok = np.isfinite(r) & (r <= max_range)
        r, a = r[ok], a[ok] + pose_WL[2]
        if not len(r):
            return
        d = np.stack([np.cos(a), np.sin(a)], axis=-1)
        o = np.asarray(pose_WL[:2], dtype=np.float64)
        ends = o + (r + behind)[:, None] * d
        stops = o + np.maximum(r - 0.5 * self.resolution, 0.0)[:, None] * d
        if self._scratch is None:
            self._scratch = np.zeros(self.shape, dtype=np.uint8)
        seg = np.stack([np.broadcast_to(self._pixel(o), stops.shape), self._pixel(stops)], axis=1)
        cv2.polylines(self._scratch, seg, False, 1, 1, cv2.LINE_8, _LINE_SHIFT)
        drawn = self._scratch.reshape(-1)
        hit = np.unique(self._flat(_cells_of(ends, self.origin, self.resolution)))
        drawn[hit] = 0  # a cell hit in this scan is not also passed
        passed = np.flatnonzero(drawn)
        drawn[passed] = 0
        flat = self.log_odds.reshape(-1)  # as update_cells, touching only this scan's cells
        flat[passed] = np.maximum(flat[passed] + L_FREE, -L_CLAMP)
        flat[hit] = np.minimum(flat[hit] + L_OCC, L_CLAMP)

    def _pixel(self, points) -> np.ndarray:
        """OpenCV's fixed-point pixel coordinates (x, y) of world points; a pixel's centre is
        at integer coordinates."""
        q = (np.asarray(points) - self.origin) / self.resolution - 0.5
        return np.round(q * (1 << _LINE_SHIFT)).astype(np.int32)

    def to_map(
        self, occupied_thresh: float = OCCUPIED_THRESH, free_thresh: float = FREE_THRESH,
        pool: int = 1,
    ) -> OccupancyMap:  # fmt: skip
        """The three-state :class:`OccupancyMap` (ROS's thresholds on p).

        With ``pool`` > 1 the map's cells are ``pool`` x ``pool`` of the grid's: a cell is as
        likely occupied as its most likely occupied sub-cell among those a scan has reached
        (the truth's own "any part of the cell" rule: a beam through the free part of a cell
        leaves the sliver of solid it did not cross occupied), unknown if none was reached.
        """
        k = int(pool)
        h, w = self.shape
        if k < 1 or h % k or w % k:
            raise ConfigurationError(
                f"pool must be a positive divisor of the grid's shape {self.shape}, got {pool}; "
                "build the grid with the shape of the map times pool"
            )
        sub = self.log_odds.reshape(h // k, k, w // k, k)
        seen = np.where(sub != 0.0, sub, -np.inf).max(axis=(1, 3))
        p = 1.0 - 1.0 / (1.0 + np.exp(seen))
        state = np.full(seen.shape, UNKNOWN, dtype=np.int8)
        state[p > occupied_thresh] = OCCUPIED
        state[np.isfinite(seen) & (p < free_thresh)] = FREE
        return OccupancyMap(state, self.resolution * k, self.origin)


def save_map(m: OccupancyMap, directory, name: str = "map") -> tuple[Path, Path]:
    """Write ``name.pgm`` and ``name.yaml`` (ROS map_server's format) into ``directory``.

    Returns the two paths.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    img = np.full(m.shape, PGM_UNKNOWN, dtype=np.uint8)
    img[m.state == FREE] = PGM_FREE
    img[m.state == OCCUPIED] = PGM_OCCUPIED
    img = img[::-1]  # the image's top row is the largest y
    h, w = img.shape
    pgm = d / f"{name}.pgm"
    pgm.write_bytes(b"P5\n# CREATOR: labkit.mobile.grid\n%d %d\n255\n" % (w, h) + img.tobytes())
    yaml = d / f"{name}.yaml"
    yaml.write_text(
        f"image: {name}.pgm\n"
        f"resolution: {m.resolution:.6f}\n"
        f"origin: [{m.origin[0]:.6f}, {m.origin[1]:.6f}, 0.000000]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n"
        "mode: trinary\n"
    )
    return pgm, yaml


def _read_pgm(path: Path) -> np.ndarray:
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:  # magic, width, height, maxval (comments skipped)
        m = re.compile(rb"\s*(#[^\n]*\n\s*)*(\S+)").match(data, pos)
        if m is None:
            raise ConfigurationError(f"{path} is not a PGM image (its header is cut short)")
        tokens.append(m.group(2))
        pos = m.end()
    if tokens[0] != b"P5":
        raise ConfigurationError(f"{path} is not a binary PGM (P5) image; save it with map_saver")
    w, h, maxval = (int(t) for t in tokens[1:])
    pixels = data[pos + 1 : pos + 1 + w * h]
    if maxval > 255 or len(pixels) != w * h:
        raise ConfigurationError(f"{path}: expected {w} x {h} 8-bit pixels, the file is short")
    return np.frombuffer(pixels, dtype=np.uint8).reshape(h, w)


def _read_yaml(path: Path) -> dict:
    out = {}
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or ":" not in line:
            continue
        key, value = (s.strip() for s in line.split(":", 1))
        value = value.strip("'\"")
        if value.startswith("["):
            out[key] = [float(v) for v in value.strip("[]").split(",")]
        else:
            try:
                out[key] = float(value)
            except ValueError:
                out[key] = value
    return out


def load_map(directory, name: str = "map") -> OccupancyMap:
    """Read a map written by :func:`save_map` or by ROS's ``map_saver`` (yaw 0)."""
    yaml = Path(directory) / f"{name}.yaml"
    if not yaml.is_file():
        raise ConfigurationError(f"no {yaml}; write one with `labkit map --out {directory}`")
    meta = _read_yaml(yaml)
    missing = {"image", "resolution", "origin"} - set(meta)
    if missing:
        raise ConfigurationError(f"{yaml} lacks {sorted(missing)}")
    if abs(meta["origin"][2]) > 1e-9:
        raise ConfigurationError(f"{yaml}: a rotated origin (yaw {meta['origin'][2]}) is not read")
    img = _read_pgm(yaml.parent / str(meta["image"]))[::-1].astype(np.float64)
    p = img / 255.0 if meta.get("negate", 0) else (255.0 - img) / 255.0
    state = np.full(img.shape, UNKNOWN, dtype=np.int8)
    state[p > meta.get("occupied_thresh", OCCUPIED_THRESH)] = OCCUPIED
    state[p < meta.get("free_thresh", FREE_THRESH)] = FREE
    return OccupancyMap(state, float(meta["resolution"]), tuple(meta["origin"][:2]))
