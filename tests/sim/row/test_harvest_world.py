"""The harvest's truth side in PyBullet: the footprint the lidar cannot see but the scorer can,
and people who wait for and walk round a base standing still."""

import numpy as np
import pytest

from labkit.sim.row.harvest_world import PERSON_CLEARANCE, PERSON_PATIENCE, HarvestWorld
from labkit.sim.row.layout import Person, RowLayout, sample_row_scene
from labkit.sim.row.world import RowWorld

SMALL = RowLayout(n_rows=1, row_length=2.0)


@pytest.fixture(scope="module")
def world():
    w = HarvestWorld(sample_row_scene(0, SMALL))
    yield w
    w.close()


def test_the_lidar_does_not_see_the_footprint(world):
    plain = RowWorld(sample_row_scene(0, SMALL))
    try:
        for pose in ([-1.0, -0.8, 0.0], [0.7, -0.6, 0.3]):
            world.pose = plain.pose = np.asarray(pose)
            world.contacts()  # puts the footprint where the base is
            np.testing.assert_array_equal(world.cast()[0], plain.cast()[0])
    finally:
        plain.close()


def test_contacts_name_what_the_footprint_touches(world):
    world.pose = np.array([-1.0, -0.8, 0.0])  # the dock: nothing within reach
    assert world.contacts() == {}
    world.pose = np.array([0.0, -0.3, 0.0])  # over the row's first post
    assert "post" in world.contacts().values()
    world.pose = np.array([0.25, -0.25, 0.0])  # over the first plant and its block
    assert {"block", "plant"} <= set(world.contacts().values())


def test_people_wait_for_then_walk_round_a_base_standing_still():
    L = SMALL
    scene = sample_row_scene(0, L)
    x = L.row_length + 0.6
    walker = Person((x, -1.6), (x, 1.6), speed=0.8, phase=0.0, reflectivity=0.5)
    from dataclasses import replace

    w = HarvestWorld(replace(scene, people=(walker,)))
    try:
        w.pose = np.array([x, 0.0, 0.5 * np.pi])  # across the person's lane
        gaps, t_stood = [], 0.0
        for _ in range(int(6.0 / 0.02)):
            before = w.positions[0].copy()
            w.wait(0.02)
            gaps.append(float(w.footprint_distance(w.positions[0])) - walker.radius)
            if np.allclose(before, w.positions[0]):
                t_stood += 0.02
        gaps = np.array(gaps)
        assert gaps.min() >= PERSON_CLEARANCE - 1e-6  # never walks into it
        assert t_stood >= PERSON_PATIENCE - 0.05  # waited first
        assert w.positions[0][1] > 0.5  # then got past it
    finally:
        w.close()
