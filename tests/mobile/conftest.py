"""Shared fixtures of the mobile platform's tests: an analytic room with boxes, and its map."""

import numpy as np
import pytest

from labkit.mobile.grid import FREE, OCCUPIED, UNKNOWN, OccupancyMap
from labkit.mobile.lidar import LidarSpec, cast_rays, segments_of_boxes

#: A 6 x 4 m room (walls on the outside of [0, 6] x [0, 4]) with three boxes.
BOXES = np.array([[1.5, 1.0, 0.2, 0.3], [3.7, 2.9, 0.4, 0.15], [4.8, 1.2, 0.15, 0.15]])
ROOM = (6.0, 4.0)


def room_segments() -> np.ndarray:
    w, h = ROOM
    walls = segments_of_boxes([[w / 2, h / 2]], [[w / 2, h / 2]], [0.0])
    boxes = segments_of_boxes(BOXES[:, :2], BOXES[:, 2:], np.zeros(len(BOXES)))
    return np.vstack([walls, boxes])


def room_ranges(pose, spec: LidarSpec, rng=None) -> np.ndarray:
    """The lidar's ranges from ``pose`` in the room (noisy if ``rng`` is given)."""
    a = spec.angles + pose[2]
    d = np.stack([np.cos(a), np.sin(a)], axis=-1)
    r, _ = cast_rays(np.broadcast_to(pose[:2], d.shape), d, segments=room_segments(), r_max=12)
    if rng is not None:
        r = r + spec.sigma * rng.standard_normal(r.shape)
    return r


def room_map(resolution: float = 0.05) -> OccupancyMap:
    """The room's true three-state map: wall and box cells occupied, the rest free."""
    w, h = ROOM
    pad = 2
    shape = (int(round(h / resolution)) + 2 * pad, int(round(w / resolution)) + 2 * pad)
    origin = (-pad * resolution, -pad * resolution)
    m = OccupancyMap(np.full(shape, FREE, dtype=np.int8), resolution, origin)
    c = m.centres()
    occ = (c[..., 0] < 0) | (c[..., 0] > w) | (c[..., 1] < 0) | (c[..., 1] > h)
    for x, y, hx, hy in BOXES:
        occ |= (np.abs(c[..., 0] - x) <= hx) & (np.abs(c[..., 1] - y) <= hy)
    state = np.where(occ, OCCUPIED, FREE).astype(np.int8)
    state[0], state[-1], state[:, 0], state[:, -1] = UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN
    return OccupancyMap(state, resolution, origin)


@pytest.fixture
def room():
    return room_map()
