"""The rows in PyBullet: the lidar's batched rays against the numpy caster, the wheels and the
encoders, and determinism."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.mobile.lidar import cast_rays, segments_of_boxes
from labkit.mobile.odometry import integrate, wheel_travel_from_ticks
from labkit.sim.row.layout import RowLayout, sample_row_scene
from labkit.sim.row.world import RowIO, RowWorld, WheelModel

SMALL = RowLayout(n_rows=1, row_length=2.0)


@pytest.fixture(scope="module")
def world():
    w = RowWorld(sample_row_scene(0, SMALL))
    yield w
    w.close()


def _numpy_truth(scene, pose, spec):
    """The same rays cast by plain numpy against the solids the lidar's plane cuts."""
    cut = [s for s in scene.solids if s.cuts(spec.height)]
    boxes = [s for s in cut if s.shape == "box"]
    segs = segments_of_boxes(
        [b.centre for b in boxes], [b.size for b in boxes], [b.yaw for b in boxes]
    )
    circles = [(*s.centre, s.size[0]) for s in cut if s.shape == "cylinder" and not s.lying]
    a = spec.angles + pose[2]
    d = np.stack([np.cos(a), np.sin(a)], axis=-1)
    return cast_rays(np.broadcast_to(pose[:2], d.shape), d, segs, circles, spec.r_max)


@pytest.mark.parametrize("pose", [(-1.0, -0.8, 0.0), (1.3, 0.8, 2.5), (-1.6, 0.2, -1.0)])
def test_batched_rays_agree_with_the_numpy_caster(world, pose):
    r, cos, _ = world.cast(np.asarray(pose))
    ref, ref_cos = _numpy_truth(world.scene, np.asarray(pose), world.lidar)
    hit = np.isfinite(ref)
    assert np.mean(np.isfinite(r) != hit) < 0.005
    # the same to rounding, but for a few grazing beams past a trolley's 3 cm legs (Bullet's
    # cylinders carry a collision margin of a millimetre or so)
    d = np.abs(r[hit] - ref[hit])
    assert np.median(d) < 1e-9 and np.mean(d > 2e-3) < 0.01
    far = (ref_cos > 0.2) & hit
    assert np.percentile(np.abs(cos[far] - ref_cos[far]), 90) < 0.02


def test_every_block_of_a_long_row_is_solid():
    """More blocks than one PyBullet compound holds (16): the far ones stop the rays too."""
    scene = sample_row_scene(0, RowLayout(n_rows=1, row_length=9.5))
    assert sum(s.kind == "block" for s in scene.solids) > 16
    with RowWorld(scene) as w:
        pose = np.array([8.0, -0.8, np.pi / 2])  # in the path, facing the row's far blocks
        r, _, _ = w.cast(pose)
        ref, _ = _numpy_truth(scene, pose, w.lidar)
    hit = np.isfinite(ref) & (ref < 1.0)  # the blocks and posts in front
    assert hit.sum() > 50
    assert np.mean(np.abs(r[hit] - ref[hit]) > 1e-3) < 0.02  # (grazing beams past a corner)


def test_dark_crate_drops_returns(world):
    """Facing the black crate from the dock's side, many of its beams come back empty."""
    crate = next(s for s in world.scene.solids if s.kind == "crate")
    pose = np.array([crate.centre[0] + 0.8, crate.centre[1], np.pi])
    r, _, refl = world.cast(pose)
    on_crate = np.isfinite(r) & (refl < world.lidar.dark_reflectivity)
    assert on_crate.sum() > 20
    rng = np.random.default_rng(0)
    from labkit.mobile.lidar import measure

    z = measure(r, np.ones_like(r), refl, rng, world.lidar)
    assert 0.3 < np.mean(~np.isfinite(z[on_crate])) < 0.75


def test_wheels_limits_and_encoders():
    scene = sample_row_scene(0, SMALL)
    w = RowWorld(scene, wheels=WheelModel(radius_sd=0, track_sd=0, slip_mean=0, slip_sd=0,
                                          slip_per_accel=0))  # fmt: skip
    try:
        io = RowIO(w)
        speeds = []
        for _ in range(150):  # 3 s asking for 5 m/s
            io.drive(5.0, 0.0)
            speeds.append(w.twist[0])
        assert max(speeds) == pytest.approx(w.base.v_max)
        assert np.max(np.diff(speeds)) <= w.base.a_max * io.dt + 1e-12
        start = np.asarray(scene.dock)
        dl, dr = wheel_travel_from_ticks(io.encoders(), w.base)
        odo = integrate(start, dl, dr, w.base)
        # perfect wheels: the odometry is the truth up to the encoders' quantisation
        assert np.hypot(*(odo[:2] - w.pose[:2])) < 1e-3
    finally:
        w.close()


def test_slip_makes_the_odometry_over_read():
    scene = sample_row_scene(0, SMALL)
    with RowWorld(scene, wheels=WheelModel(radius_sd=0, track_sd=0, slip_mean=0.02)) as w:
        io = RowIO(w)
        for _ in range(200):
            io.drive(0.5, 0.0)
        dl, dr = wheel_travel_from_ticks(io.encoders(), w.base)
        travelled = np.hypot(*(w.pose[:2] - np.asarray(scene.dock)[:2]))
        assert 0.5 * (dl + dr) > travelled * 1.01


def test_same_seed_same_scans_bit_for_bit():
    out = []
    for _ in range(2):
        with RowWorld(sample_row_scene(2, SMALL)) as w:
            io = RowIO(w)
            scans = [io.drive(0.3, 0.1) for _ in range(10)]
            out.append((np.concatenate([s.ranges for s in scans if s is not None]), w.pose.copy(),
                        io.encoders()))  # fmt: skip
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert np.array_equal(out[0][2], out[1][2])


def test_the_controllers_window_has_no_pose():
    with RowWorld(sample_row_scene(0, SMALL)) as w:
        io = RowIO(w)
        public = {n for n in dir(io) if not n.startswith("_")}
        assert public == {"base", "dt", "drive", "encoders", "lidar", "tick_hooks", "ticks",
                          "ticks_per_scan", "time"}  # fmt: skip
        with pytest.raises(ConfigurationError):
            RowIO(w, dt=0.5)


def test_box_triangles_close_each_box_facing_out():
    """Each box's 12 triangles: normals away from its centre, the area its surface's."""
    from labkit.sim.row.world import box_triangles

    rng = np.random.default_rng(5)
    c, h = rng.uniform(-3, 3, (6, 2)), rng.uniform(0.02, 1.0, (6, 2))
    z0 = rng.uniform(0.0, 0.5, 6)
    z = np.column_stack([z0, z0 + rng.uniform(0.05, 1.0, 6)])
    v, t = box_triangles(c, h, z, rng.uniform(-np.pi, np.pi, 6))
    tri = v[t]  # (12 B, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.repeat(np.column_stack([c, z.mean(axis=1)]), 12, axis=0)
    assert np.all(np.einsum("nk,nk->n", n, tri.mean(axis=1) - centre) > 0)
    area = 0.5 * np.linalg.norm(n, axis=1).reshape(6, 12).sum(axis=1)
    dz = z[:, 1] - z[:, 0]
    expected = 8 * h[:, 0] * h[:, 1] + 4 * dz * (h[:, 0] + h[:, 1])
    np.testing.assert_allclose(area, expected, rtol=1e-12)


def test_rays_hit_the_boxes_meshes_exactly(world):
    """The lidar sees the boxes as triangle meshes: every beam whose first hit is a box's side
    agrees with the numpy caster to rounding (Bullet's cast at a box primitive missed by up to
    millimetres on 4 % of such beams)."""
    rng = np.random.default_rng(1)
    x0, y0, x1, y1 = world.scene.layout.interior
    spec = world.lidar
    cut = [s for s in world.scene.solids if s.cuts(spec.height)]
    boxes = [s for s in cut if s.shape == "box"]
    segs = segments_of_boxes(
        [b.centre for b in boxes], [b.size for b in boxes], [b.yaw for b in boxes]
    )
    d_all, n_all = [], 0
    for _ in range(6):
        pose = np.array([rng.uniform(x0 + 0.3, x1 - 0.3), rng.choice([-0.8, 0.8]),
                         rng.uniform(-np.pi, np.pi)])  # fmt: skip
        r, _, _ = world.cast(pose)
        full, _ = _numpy_truth(world.scene, pose, spec)
        a = spec.angles + pose[2]
        d = np.stack([np.cos(a), np.sin(a)], axis=-1)
        box_only, _ = cast_rays(np.broadcast_to(pose[:2], d.shape), d, segs, None, spec.r_max)
        on_box = np.isfinite(full) & (box_only == full)
        d_all.append(np.abs(r[on_box] - full[on_box]))
        n_all += on_box.sum()
    d = np.concatenate(d_all)
    assert n_all > 3000 and np.all(np.isfinite(d))
    assert np.mean(d > 1e-9) < 0.002, np.sort(d)[-10:]
