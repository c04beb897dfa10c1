r"""A costmap with inflation around obstacles, as Nav2's inflation layer builds it (written by
the kit to teach it).

The planner (:mod:`labkit.mobile.plan`) treats the base as a point, so the costmap grows every
obstacle by the base's size: each cell gets a cost from its distance :math:`d` (m, cell centre to
the nearest occupied cell's centre, from the exact distance transform
:func:`labkit.mobile.localise.distance_transform`) as Nav2's ``InflationLayer`` computes it:

.. math::

    c(d) = \begin{cases}
        254 & d = 0 \quad \text{(lethal: an obstacle)} \\
        253 & 0 < d \le r_\text{in} \quad \text{(inscribed: the base's centre here touches it)} \\
        \lfloor 252\, e^{-k (d - r_\text{in})} \rfloor & r_\text{in} < d \le r_\text{inf} \\
        0 & d > r_\text{inf}
    \end{cases}

with :math:`r_\text{in}` the base's inscribed radius (half its smaller side: the 550 mm width of
section 3.2's 1000 x 550 mm base, :class:`~labkit.mobile.odometry.DiffDriveSpec`), :math:`k`
the ``cost_scaling_factor`` and :math:`r_\text{inf}` the ``inflation_radius``. A centre closer
than :math:`r_\text{in}` always collides; between the inscribed and the circumscribed radius
(:func:`circumscribed_radius`) it collides for some headings; beyond it never does. The decay
makes the planner keep away from obstacles when it can. Unknown cells are
:data:`NO_INFORMATION` (255) and are not inflated, as in Nav2 with ``track_unknown_space``.

References
----------
Nav2, *Inflation Layer Parameters* and ``nav2_costmap_2d/inflation_layer.hpp``
(``computeCost``): https://docs.nav2.org/configuration/packages/costmap-plugins/inflation.html

>>> import numpy as np
>>> from labkit.mobile.grid import FREE, OCCUPIED, OccupancyMap
>>> s = np.full((1, 12), FREE, np.int8); s[0, 0] = OCCUPIED
>>> c = build_costmap(OccupancyMap(s, 0.05, (0.0, 0.0)), inflation_radius=0.5)
>>> c.cost[0].tolist()
[254, 253, 253, 253, 253, 253, 233, 201, 173, 149, 128, 0]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError
from labkit.mobile.grid import UNKNOWN, OccupancyMap, _cells_of, _centres
from labkit.mobile.localise import distance_transform
from labkit.mobile.odometry import DEFAULT_BASE, DiffDriveSpec

__all__ = [
    "Costmap",
    "build_costmap",
    "inflation_cost",
    "inscribed_radius",
    "circumscribed_radius",
    "FREE_SPACE",
    "INSCRIBED",
    "LETHAL",
    "NO_INFORMATION",
    "INFLATION_RADIUS",
    "COST_SCALING_FACTOR",
]

#: Nav2's cost values (``nav2_costmap_2d/cost_values.hpp``).
FREE_SPACE, INSCRIBED, LETHAL, NO_INFORMATION = 0, 253, 254, 255
#: Largest cost of an inflated cell outside the inscribed radius.
MAX_INFLATED = INSCRIBED - 1
#: Nav2's defaults: inflation radius (m) and the cost's decay rate (1/m).
INFLATION_RADIUS = 0.55
COST_SCALING_FACTOR = 3.0


def inscribed_radius(spec: DiffDriveSpec = DEFAULT_BASE) -> float:
    """Radius of the largest circle inside the footprint about the base's centre (m)."""
    return 0.5 * min(spec.length, spec.width)


def circumscribed_radius(spec: DiffDriveSpec = DEFAULT_BASE) -> float:
    """Radius of the smallest circle about the base's centre holding its footprint (m)."""
    return float(np.hypot(0.5 * spec.length, 0.5 * spec.width))


def inflation_cost(
    distance,
    inscribed: float,
    inflation_radius: float = INFLATION_RADIUS,
    cost_scaling_factor: float = COST_SCALING_FACTOR,
) -> np.ndarray:
    """Nav2's inflation cost (``uint8``) of cells ``distance`` (m) from the nearest obstacle."""
    d = np.asarray(distance, dtype=np.float64)
    with np.errstate(over="ignore"):
        decay = MAX_INFLATED * np.exp(-cost_scaling_factor * (d - inscribed))
    cost = np.where(d <= inflation_radius, np.floor(decay), FREE_SPACE)
    cost = np.where(d <= inscribed, INSCRIBED, cost)
    cost = np.where(d <= 0.0, LETHAL, cost)
    return cost.astype(np.uint8)


@dataclass(frozen=True)
class Costmap:
    """A costmap on an :class:`~labkit.mobile.grid.OccupancyMap`'s cells (row i = y, column j =
    x, row 0 at the smallest y; ``origin`` the corner of cell (0, 0)).

    Attributes
    ----------
    cost : ndarray of uint8, (H, W)
        Nav2's costs: :data:`FREE_SPACE` .. :data:`INSCRIBED`, :data:`LETHAL`,
        :data:`NO_INFORMATION`.
    distance : ndarray, (H, W)
        Distance (m) from each cell's centre to the nearest occupied cell's centre.
    resolution, origin, inscribed_radius, inflation_radius, cost_scaling_factor
    """

    cost: np.ndarray
    distance: np.ndarray
    resolution: float
    origin: tuple[float, float]
    inscribed_radius: float
    inflation_radius: float
    cost_scaling_factor: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.cost.shape

    def cells_of(self, points) -> np.ndarray:
        """Integer cell ``(row, column)`` of map points ``(..., 2)`` (may lie outside)."""
        return _cells_of(points, self.origin, self.resolution)

    def centres(self) -> np.ndarray:
        """Map position of every cell's centre, ``(H, W, 2)``."""
        return _centres(self.shape, self.origin, self.resolution)

    def world_of(self, cells) -> np.ndarray:
        """Map position ``(..., 2)`` of cell centres ``(..., 2)`` given as ``(row, column)``."""
        c = np.asarray(cells, dtype=np.float64)
        return np.stack(
            [
                self.origin[0] + (c[..., 1] + 0.5) * self.resolution,
                self.origin[1] + (c[..., 0] + 0.5) * self.resolution,
            ],
            axis=-1,
        )

    def inside(self, cells) -> np.ndarray:
        c = np.asarray(cells)
        h, w = self.shape
        return (c[..., 0] >= 0) & (c[..., 0] < h) & (c[..., 1] >= 0) & (c[..., 1] < w)

    def cost_at(self, points) -> np.ndarray:
        """Cost of the cells under map points ``(..., 2)`` (:data:`NO_INFORMATION` outside)."""
        c = self.cells_of(points)
        ok = self.inside(c)
        ci = np.where(ok[..., None], c, 0)
        return np.where(ok, self.cost[ci[..., 0], ci[..., 1]], NO_INFORMATION).astype(np.uint8)

    def distance_at(self, points) -> np.ndarray:
        """Distance (m) to the nearest obstacle from the cells under ``points`` (0 outside)."""
        c = self.cells_of(points)
        ok = self.inside(c)
        ci = np.where(ok[..., None], c, 0)
        return np.where(ok, self.distance[ci[..., 0], ci[..., 1]], 0.0)


def build_costmap(
    m: OccupancyMap,
    spec: DiffDriveSpec = DEFAULT_BASE,
    inflation_radius: float = INFLATION_RADIUS,
    cost_scaling_factor: float = COST_SCALING_FACTOR,
) -> Costmap:
    """The inflated costmap of map ``m`` for the base ``spec`` (see the module docstring).

    Raises
    ------
    ConfigurationError
        If ``inflation_radius`` is below the base's inscribed radius or the scaling is not
        positive.
    """
    r_in = inscribed_radius(spec)
    if inflation_radius < r_in or cost_scaling_factor <= 0:
        raise ConfigurationError(
            f"inflation_radius must be at least the base's inscribed radius {r_in} m and "
            f"cost_scaling_factor positive, got {inflation_radius} and {cost_scaling_factor}; "
            "Nav2's defaults are 0.55 m and 3.0"
        )
    d = distance_transform(m.occupied, m.resolution)
    cost = inflation_cost(d, r_in, inflation_radius, cost_scaling_factor)
    cost[m.state == UNKNOWN] = NO_INFORMATION
    return Costmap(
        cost, d, m.resolution, tuple(m.origin), r_in, float(inflation_radius),
        float(cost_scaling_factor),
    )  # fmt: skip
