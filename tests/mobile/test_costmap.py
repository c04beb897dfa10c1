"""The costmap: distances held to scipy's distance transform, Nav2's inflation cost."""

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from labkit.errors import ConfigurationError
from labkit.mobile.costmap import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    build_costmap,
    circumscribed_radius,
    inflation_cost,
    inscribed_radius,
)
from labkit.mobile.grid import UNKNOWN
from labkit.mobile.odometry import DiffDriveSpec


def test_the_paper_base_radii():
    spec = DiffDriveSpec()  # 1000 x 550 mm
    assert inscribed_radius(spec) == pytest.approx(0.275)
    assert circumscribed_radius(spec) == pytest.approx(np.hypot(0.5, 0.275))


def test_distances_match_scipy(room):
    cm = build_costmap(room)
    ref = distance_transform_edt(~room.occupied) * room.resolution
    np.testing.assert_allclose(cm.distance, ref, atol=1e-9)


def test_costs_follow_nav2s_formula(room):
    cm = build_costmap(room, inflation_radius=0.6, cost_scaling_factor=5.0)
    d = distance_transform_edt(~room.occupied) * room.resolution
    known = room.state != UNKNOWN
    r = cm.inscribed_radius
    assert np.all(cm.cost[room.occupied] == LETHAL)
    assert np.all(cm.cost[known & (d > 0) & (d <= r)] == INSCRIBED)
    band = known & (d > r) & (d <= 0.6)
    want = np.floor(252 * np.exp(-5.0 * (d[band] - r)))
    np.testing.assert_array_equal(cm.cost[band], want)
    assert np.all(cm.cost[known & (d > 0.6)] == 0)
    assert np.all(cm.cost[~known] == NO_INFORMATION)


def test_cost_decreases_with_distance():
    c = inflation_cost(np.linspace(0.0, 1.0, 101), 0.275, 0.9, 3.0).astype(int)
    assert np.all(np.diff(c) <= 0) and c[0] == LETHAL and c[-1] == 0


def test_cost_at_outside_is_unknown(room):
    cm = build_costmap(room)
    assert cm.cost_at([[-5.0, -5.0]])[0] == NO_INFORMATION
    assert cm.cost_at([[3.0, 1.0]])[0] == cm.cost[cm.cells_of([3.0, 1.0])[0], 60]


def test_inflation_radius_below_the_base_is_refused(room):
    with pytest.raises(ConfigurationError, match="inscribed radius"):
        build_costmap(room, inflation_radius=0.1)
