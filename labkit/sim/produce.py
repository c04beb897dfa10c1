"""Produce for the picking rig: sweet peppers (the targets) and distractor vegetables.

Sizes, masses and colours are those of real produce. The paper's bench picks "vegetables" lying on
a table without occlusion (section 4.1) and its greenhouse robot picks sweet peppers (section 3.2);
the kit's pointed sweet peppers (Romano type) lie on their side, so their long axis gives the
orientation the paper measures. Distractors differ from peppers by colour (aubergine), by shape
(round tomato, thin cucumber) or both, so that the recognition step has work to do.

Shapes are PyBullet capsules (a cylinder with hemispherical ends, axis along local z) and spheres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError

__all__ = ["ProduceSpec", "CATALOGUE", "TARGETS", "DISTRACTORS", "Placed", "sample_layout"]


@dataclass(frozen=True)
class ProduceSpec:
    """One kind of produce.

    Attributes
    ----------
    name : str
    target : bool
        True for the produce the robot should pick (sweet peppers).
    shape : {"capsule", "sphere"}
    radius : float
        Metres (capsule or sphere).
    length : float
        Capsule cylinder length (m); 0 for spheres. Total length is ``length + 2 radius``.
    mass : float
        kg.
    rgba : tuple of 4 floats
        Colour.
    size_jitter : float
        Relative random variation of radius and length between individuals.
    """

    name: str
    target: bool
    shape: str
    radius: float
    length: float
    mass: float
    rgba: tuple[float, float, float, float]
    size_jitter: float = 0.08

    @property
    def total_length(self) -> float:
        return self.length + 2.0 * self.radius


CATALOGUE: dict[str, ProduceSpec] = {
    spec.name: spec
    for spec in (
        ProduceSpec("red_pepper", True, "capsule", 0.028, 0.070, 0.14, (0.78, 0.08, 0.06, 1.0)),
        ProduceSpec("yellow_pepper", True, "capsule", 0.028, 0.065, 0.13, (0.92, 0.72, 0.05, 1.0)),
        ProduceSpec("green_pepper", True, "capsule", 0.027, 0.065, 0.13, (0.18, 0.55, 0.10, 1.0)),
        ProduceSpec("tomato", False, "sphere", 0.034, 0.0, 0.15, (0.85, 0.14, 0.08, 1.0)),
        ProduceSpec("cucumber", False, "capsule", 0.019, 0.150, 0.22, (0.10, 0.33, 0.12, 1.0)),
        ProduceSpec("aubergine", False, "capsule", 0.033, 0.090, 0.25, (0.28, 0.08, 0.30, 1.0)),
    )
}
TARGETS = tuple(n for n, s in CATALOGUE.items() if s.target)
DISTRACTORS = tuple(n for n, s in CATALOGUE.items() if not s.target)


@dataclass(frozen=True)
class Placed:
    """A produce item as placed by the scenario (ground truth; the controller never sees it)."""

    spec: ProduceSpec
    x: float
    y: float
    yaw: float
    radius: float
    length: float

    @property
    def footprint(self) -> float:
        """Radius (m) of the circle that contains the item seen from above."""
        return 0.5 * self.length + self.radius

    def segment(self) -> tuple[np.ndarray, np.ndarray]:
        """End points (x, y) of the item's axis seen from above (equal for a sphere)."""
        h = 0.5 * self.length
        d = np.array([np.cos(self.yaw), np.sin(self.yaw)]) * h
        c = np.array([self.x, self.y])
        return c - d, c + d

    def gap(self, other: "Placed") -> float:
        """Clearance (m) between the two items seen from above (negative if they overlap)."""
        return _segment_distance(*self.segment(), *other.segment()) - self.radius - other.radius


def _segment_distance(a0, a1, b0, b1) -> float:
    """Shortest distance between 2-D segments a0-a1 and b0-b1 (plain floats: a layout calls this
    thousands of times on 2-vectors, where numpy's per-call cost would dominate).

    >>> _segment_distance((0, 0), (1, 0), (0.5, -1), (0.5, 1))  # crossing
    0.0
    >>> _segment_distance((0, 0), (1, 0), (2, 1), (2, 3))
    1.4142135623730951
    """
    (ax0, ay0), (ax1, ay1), (bx0, by0), (bx1, by1) = (map(float, v) for v in (a0, a1, b0, b1))

    def point_seg(px, py, sx0, sy0, sx1, sy1):
        dx, dy = sx1 - sx0, sy1 - sy0
        L2 = dx * dx + dy * dy
        t = 0.0 if L2 == 0.0 else min(max(((px - sx0) * dx + (py - sy0) * dy) / L2, 0.0), 1.0)
        return math.hypot(px - (sx0 + t * dx), py - (sy0 + t * dy))

    dax, day, dbx, dby = ax1 - ax0, ay1 - ay0, bx1 - bx0, by1 - by0
    cross = dax * dby - day * dbx
    if cross != 0.0:  # proper intersection?
        wx, wy = bx0 - ax0, by0 - ay0
        t = (wx * dby - wy * dbx) / cross
        u = (wx * day - wy * dax) / cross
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return 0.0
    return min(
        point_seg(ax0, ay0, bx0, by0, bx1, by1),
        point_seg(ax1, ay1, bx0, by0, bx1, by1),
        point_seg(bx0, by0, ax0, ay0, ax1, ay1),
        point_seg(bx1, by1, ax0, ay0, ax1, ay1),
    )


def sample_layout(
    rng: np.random.Generator,
    area: tuple[float, float, float, float],
    n_targets: int,
    n_distractors: int,
    clearance: float = 0.02,
    max_tries: int = 200,
    max_layouts: int = 50,
) -> list[Placed]:
    """Place produce at random positions and yaws in ``area`` = (x0, x1, y0, y1) without
    overlap: footprints stay ``clearance`` apart (no occlusion, as in section 4.1).

    >>> import numpy as np
    >>> items = sample_layout(np.random.default_rng(0), (0.3, 0.5, -0.15, 0.15), 3, 2)
    >>> len(items), sum(p.spec.target for p in items)
    (5, 3)
    """
    if n_targets < 0 or n_distractors < 0 or n_targets + n_distractors == 0:
        raise ConfigurationError("need at least one item and no negative counts")
    x0, x1, y0, y1 = area
    names = [TARGETS[int(rng.integers(len(TARGETS)))] for _ in range(n_targets)]
    names += [DISTRACTORS[int(rng.integers(len(DISTRACTORS)))] for _ in range(n_distractors)]
    for _ in range(max_layouts):  # a greedy placement can paint itself into a corner: start again
        placed: list[Placed] = []
        for name in names:
            spec = CATALOGUE[name]
            j = 1.0 + spec.size_jitter * rng.uniform(-1.0, 1.0, size=2)
            r, L = spec.radius * j[0], spec.length * j[1]
            for _ in range(max_tries):
                yaw = float(rng.uniform(-np.pi, np.pi))
                # keep the whole item inside the area
                ex = abs(np.cos(yaw)) * L / 2 + r
                ey = abs(np.sin(yaw)) * L / 2 + r
                if x1 - x0 <= 2 * ex or y1 - y0 <= 2 * ey:
                    continue
                cand = Placed(
                    spec,
                    float(rng.uniform(x0 + ex, x1 - ex)),
                    float(rng.uniform(y0 + ey, y1 - ey)),
                    yaw,
                    float(r),
                    float(L),
                )
                if all(cand.gap(p) >= clearance for p in placed):
                    placed.append(cand)
                    break
            else:
                break
        else:
            return placed
    raise ConfigurationError(
        f"could not place {len(names)} items without overlap in area {area}; "
        "use fewer items or a larger area"
    )
