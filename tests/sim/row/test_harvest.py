"""The row coordinator's decisions, with fakes for the base, the localisation and the picker
(no PyBullet): where it stops, that it picks only standing still, and that it stops for what
enters its protective field."""

from types import SimpleNamespace

import numpy as np
import pytest

from labkit.mobile.costmap import build_costmap
from labkit.mobile.grid import FREE, OccupancyMap
from labkit.mobile.lidar import DEFAULT_LIDAR, Scan
from labkit.mobile.odometry import DEFAULT_BASE, integrate
from labkit.mobile.plan import DEFAULT_WINDOW, peppers_in_base
from labkit.mobile.se2 import compose, inverse, points_to
from labkit.sim.row import harvest
from labkit.sim.row.harvest import RowCoordinator, RowFailure, side_lines
from labkit.sim.row.layout import RowLayout, in_dock_frame
from labkit.sim.row.picking import GANTRY_B, gantry_from_base, window_from_greenhouse
from labkit.sim.task import Abort

LAYOUT = RowLayout(n_rows=1, row_length=1.0)


class FakeIO:
    """A perfect base in the map frame: the twist is what it does; a scan every 5 ticks, empty
    unless ``obstacle(t)`` puts a return ahead."""

    dt = 0.02
    ticks_per_scan = 5
    base = DEFAULT_BASE
    lidar = DEFAULT_LIDAR

    def __init__(self, obstacle=None):
        self.pose = np.zeros(3)
        self.time = 0.0
        self.ticks = 0
        self.twist = np.zeros(2)
        self.wheels = np.zeros(2)
        self.obstacle = obstacle
        self.log = []  # (time, v, w)

    def encoders(self):
        return np.floor(self.wheels / (2 * np.pi * self.base.wheel_radius) * 4096).astype(int)

    def drive(self, v, w):
        self.twist = np.array([v, w])
        self.log.append((self.time, v, w))
        dl = (v - 0.5 * self.base.track * w) * self.dt
        dr = (v + 0.5 * self.base.track * w) * self.dt
        self.pose = integrate(self.pose, dl, dr, self.base)
        self.wheels += (dl, dr)
        self.time += self.dt
        self.ticks += 1
        if self.ticks % self.ticks_per_scan:
            return None
        r = np.full(self.lidar.n_beams, np.inf)
        if self.obstacle is not None and self.obstacle(self.time):
            r[np.argmin(np.abs(self.lidar.angles))] = 0.5 * self.base.length + 0.1  # dead ahead
        return Scan(r, self.time, self.lidar)


class FakeLocaliser:
    """Knows the pose exactly."""

    def __init__(self, io):
        self.io = io
        self.belief = io.pose.copy()

    def tick(self, scan=None):
        self.belief = self.io.pose.copy()
        return self.belief


class FakePicker:
    """Sees the stems within the cameras' view (the gantry's side, +-0.2 m along the row) and
    records the base's state at every pick."""

    def __init__(self, io, stems_M):
        self.io, self.stems = io, np.asarray(stems_M, float)
        self.picks = []

    def look(self):
        q = peppers_in_base(self.io.pose, self.stems)
        g = gantry_from_base(q)
        return q[(np.abs(g[:, 1]) < 0.2) & (g[:, 0] > 0) & (g[:, 0] < 0.6)]

    def pick(self, stop):
        self.picks.append((self.io.pose.copy(), self.io.twist.copy(), self.io.log[-3:]))
        return []


def free_costmap():
    x0, y0, x1, y1 = LAYOUT.interior
    corners = in_dock_frame([[x0, y0], [x1, y1]], LAYOUT)
    res = 0.05
    w = int(np.ceil((corners[1, 0] - corners[0, 0]) / res))
    h = int(np.ceil((corners[1, 1] - corners[0, 1]) / res))
    return build_costmap(OccupancyMap(np.full((h, w), FREE, np.int8), res, tuple(corners[0])))


def stems_of_side_a(xs):
    """Stems in M that the first side's working line brings into the window (5 cm in front of
    the row's axis, at the window's height)."""
    W = np.column_stack([xs, np.full(len(xs), -0.05)])
    return np.column_stack([in_dock_frame(W, LAYOUT), np.full(len(xs), 0.96)])


class FailingPicker(FakePicker):
    """Its first pick at each stem's first stop reports ``failure`` (the greenhouse
    controller's own word), the next pick succeeds."""

    def __init__(self, io, stems_M, failure):
        super().__init__(io, stems_M)
        self.failure, self.failed = failure, False

    def pick(self, stop):
        super().pick(stop)
        fail, self.failed = not self.failed, not self.failed
        return [SimpleNamespace(success=not fail, reported=self.failure if fail else None)]


def run(stems, obstacle=None, picker=None, pose_MW=None):
    io = FakeIO(obstacle)
    picker = FakePicker(io, stems) if picker is None else picker(io, stems)
    co = RowCoordinator(io, FakeLocaliser(io), free_costmap(), picker, LAYOUT, pose_MW=pose_MW)
    rep = co.run()
    return io, picker, co, rep


def test_the_window_is_the_greenhouse_gantrys_reach():
    w = window_from_greenhouse()
    np.testing.assert_allclose(w.size, DEFAULT_WINDOW.size, atol=1e-12)
    np.testing.assert_allclose(w.centre_B, DEFAULT_WINDOW.centre_B, atol=1e-12)
    assert GANTRY_B[1] + 0.16 == pytest.approx(DEFAULT_WINDOW.centre_B[1] - 0.09)


def test_side_lines_face_the_row_with_the_gantry():
    """Both sides' headings put the row on the base's left, at the window's depth."""
    for ends, heading in side_lines(LAYOUT, 0):
        stem = np.array([[0.5, -0.05]]) if heading == 0.0 else np.array([[0.5, 0.05]])
        b = points_to(inverse([*ends[0], heading]), stem)[0]
        assert b[1] == pytest.approx(DEFAULT_WINDOW.centre_B[1], abs=1e-9)


@pytest.mark.slow
def test_every_seen_stem_is_in_the_window_at_a_stop_and_picks_are_standing_still():
    stems = stems_of_side_a(np.array([0.12, 0.30, 0.55, 0.62, 0.90]))
    io, picker, co, rep = run(stems)
    assert rep.success, rep.detail
    assert picker.picks, "it never stopped to pick"
    held = np.zeros(len(stems), bool)
    for pose, twist, last in picker.picks:
        held |= DEFAULT_WINDOW.holds(peppers_in_base(pose, stems))
        assert np.all(twist == 0.0)  # the last command before the pick was zero ...
        assert all(v == 0.0 and w == 0.0 for _, v, w in last)  # ... for a few ticks
    assert held.all(), np.flatnonzero(~held)
    assert len(picker.picks) < len(stems)  # near stems share a stop


@pytest.mark.slow
@pytest.mark.parametrize("x", [0.62, 0.68, 0.74])
def test_a_stem_first_seen_while_driving_gets_its_stop(x):
    """A lone stem that comes into view with the base at speed: its (centred) stop is planned
    where the base can still brake, not at the window's centre behind the braking distance
    (where the replanning refused it and the stem was driven past)."""
    stems = stems_of_side_a(np.array([x]))
    io, picker, co, rep = run(stems)
    assert rep.success and len(picker.picks) >= 1
    assert any(DEFAULT_WINDOW.holds(peppers_in_base(pose, stems))[0] for pose, _, _ in picker.picks)


def test_nothing_seen_no_stop():
    io, picker, co, rep = run(np.zeros((0, 3)))
    assert rep.success and picker.picks == []
    assert rep.looks > 5  # it kept looking along both sides


def test_an_intrusion_stops_the_base_until_the_field_clears():
    blocked = (3.0, 6.0)
    io, picker, co, rep = run(np.zeros((0, 3)), obstacle=lambda t: blocked[0] <= t < blocked[1])
    assert rep.success and co.safety.stops >= 1
    log = np.array(io.log)
    during = log[(log[:, 0] > blocked[0] + 0.12) & (log[:, 0] < blocked[1])]
    assert len(during) and np.all(during[:, 1] == 0.0)  # no forward command while blocked
    after = log[log[:, 0] > blocked[1] + co.safety.params.hold_time + 0.1]
    assert np.any(after[:, 1] > 0.0)  # and it went on


@pytest.mark.slow
@pytest.mark.parametrize("failure", ["occluded", "dropped"])
def test_a_pick_the_controller_says_failed_is_tried_again_from_a_second_viewpoint(failure):
    """One stem: the first pick reports occluded, so the base moves on 2-6 cm with the stem
    still in the window and picks once more, standing still; after a drop (the pepper is
    gone) it does not."""
    stems = stems_of_side_a(np.array([0.5]))
    io, picker, co, rep = run(stems, picker=lambda io, st: FailingPicker(io, st, failure))
    assert rep.success, rep.detail
    if failure == "dropped":
        assert rep.retries == 0 and len(picker.picks) == 1
        return
    assert rep.retries == 1 and len(picker.picks) == 2
    (a, _, _), (b, twist, last) = picker.picks
    moved = points_to(inverse(a), b[:2][None])[0]
    assert 0.02 - 0.011 <= moved[0] <= 0.06 + 0.011 and abs(moved[1]) < 0.01
    assert DEFAULT_WINDOW.holds(peppers_in_base(b, stems)).all()
    assert np.all(twist == 0.0) and all(v == 0.0 and w == 0.0 for _, v, w in last)


def test_the_working_lines_follow_the_drawing_where_it_lies_in_the_map():
    """A drawing 5 cm to the left in the map: the base drives the line 5 cm to the left."""
    shift = np.array([0.0, 0.05, 0.0])
    pose_MW = compose(shift, inverse(LAYOUT.dock))
    io, picker, co, rep = run(np.zeros((0, 3)), pose_MW=pose_MW)
    assert rep.success
    line_M = points_to(pose_MW, side_lines(LAYOUT, 0)[1][0])  # the last side, where it ends
    assert io.pose[1] == pytest.approx(line_M[1, 1], abs=0.01)
    assert (
        abs(io.pose[1] - points_to(inverse(LAYOUT.dock), side_lines(LAYOUT, 0)[1][0])[1, 1]) > 0.04
    )


class PostIO(FakeIO):
    """:class:`FakeIO` with a round post standing in the map frame (``centre``, ``radius``),
    seen by a lidar with seeded range noise (the scanner's sigma)."""

    def __init__(self, centre, radius=0.02, seed=0):
        super().__init__()
        self.centre, self.radius = np.asarray(centre, float), radius
        self.rng = np.random.default_rng(seed)

    def drive(self, v, w):
        scan = super().drive(v, w)
        if scan is None:
            return None
        c = points_to(inverse(self.pose), self.centre[None])[0]  # the post in the base frame
        a = self.lidar.angles
        u = np.column_stack([np.cos(a), np.sin(a)])
        along = u @ c
        miss = along**2 - (c @ c - self.radius**2)
        r = np.where(miss >= 0, along - np.sqrt(np.maximum(miss, 0.0)), np.inf)
        r = np.where(
            (r > 0) & np.isfinite(r), r + self.rng.normal(0, self.lidar.sigma, len(r)), np.inf
        )
        return Scan(r, self.time, self.lidar)


def drive_past_post(post_B_at_goal, goal_x=2.0, seed=0):
    """Drive straight from the origin to ``(goal_x, 0)``, heading 0, with a post whose nearest
    point lies at ``post_B_at_goal`` in the base frame once the base stands at the goal."""
    x, y = post_B_at_goal
    io = PostIO([goal_x + x, y + np.sign(y) * 0.02], seed=seed)
    co = RowCoordinator(io, FakeLocaliser(io), free_costmap(), FakePicker(io, np.zeros((0, 3))),
                        LAYOUT)  # fmt: skip
    path = np.array([[0.0, 0.0], [goal_x, 0.0]])
    return io, co, co._follower(path, 0.0, 0.3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_post_at_the_fields_edge_does_not_hold_a_base_creeping_into_its_stop(seed, monkeypatch):
    """The 6 m rows' stall: a post 7.5 cm beside the footprint and 13 cm ahead of its front
    at the goal (-29 degrees, 0.72 m) sits at the fixed 8 cm field's lateral edge; the range
    noise flickered it in and out, the field was never clear for its hold time, and the
    creeping command was cut to nothing until the drive's timeout. The field that shrinks with
    the speed lets the base reach its goal, slowing down past the post, with no recovery."""
    monkeypatch.setattr(harvest, "DRIVE_TIMEOUT_S", 60.0)
    io, co, f = drive_past_post((0.63, -0.35), seed=seed)
    co._drive(f)
    assert f.done and io.pose[0] == pytest.approx(2.0, abs=0.02)
    assert co.recoveries == 0 and io.time < 30.0


def test_a_post_on_the_path_ends_the_drive_blocked_after_the_recoveries(monkeypatch):
    """A post dead ahead of the goal's path: the base slows, stops short of it, backs out and
    tries again MAX_RECOVERIES times, then gives up with a typed cause (never a hang)."""
    io, co, f = drive_past_post((-0.5, 0.0))  # 1 m short of the goal, on the path
    with pytest.raises(Abort) as e:
        co._drive(f)
    assert e.value.failure == RowFailure.BLOCKED
    assert co.recoveries == harvest.MAX_RECOVERIES
    log = np.array(io.log)
    assert np.any(log[:, 1] < 0.0)  # it backed out
    assert io.pose[0] + 0.5 * DEFAULT_BASE.length < 1.5 - 0.02  # never touched the post
