"""The protective field: its edge, its growth with speed, what it ignores, its hysteresis."""

from dataclasses import replace

import numpy as np
import pytest

from labkit.mobile.lidar import DEFAULT_LIDAR, Scan
from labkit.mobile.odometry import DEFAULT_BASE
from labkit.mobile.safety import (
    SafetyMonitor,
    SafetyParams,
    clear_speed,
    field_box,
    intrusions,
    protective_length,
    side_margin,
)

P = SafetyParams()
FRONT = 0.5 * DEFAULT_BASE.length


def scan_with(points, t=0.0):
    """A scan with returns at the given base-frame points (lidar at the base's centre)."""
    a = DEFAULT_LIDAR.angles
    r = np.full(len(a), np.inf)
    for x, y in points:
        i = int(np.argmin(np.abs(np.angle(np.exp(1j * (a - np.arctan2(y, x)))))))
        r[i] = np.hypot(x, y)
    return Scan(r, t), a


def beam_point(dist_ahead):
    """A return straight ahead (beam angle 0 exists: -pi + 360 * 0.5 deg)."""
    return [(FRONT + dist_ahead, 0.0)]


def test_length_is_reaction_plus_braking_plus_margin():
    v = 0.6
    want = v * P.reaction_time + v**2 / (2 * P.brake_decel) + P.margin
    assert protective_length(v, P) == pytest.approx(want)
    assert protective_length(-v, P) == pytest.approx(want)
    assert protective_length(0.0, P) == pytest.approx(P.margin)


def test_a_point_at_the_edge():
    v = 0.4
    d = protective_length(v, P)
    inside, _ = scan_with(beam_point(d - 1e-3))
    outside, _ = scan_with(beam_point(d + 1e-3))
    assert intrusions(inside, v).any() and not intrusions(outside, v).any()
    x0, x1, y0, y1 = field_box(v)
    side_in, _ = scan_with([(x0 + 0.1, y1 - 1e-3)])
    side_out, _ = scan_with([(x0 + 0.1, y1 + 0.02)])
    assert intrusions(side_in, v).any() and not intrusions(side_out, v).any()


def test_the_field_grows_with_speed():
    s, _ = scan_with(beam_point(0.6))
    assert intrusions(s, 0.6).any()
    assert not intrusions(s, 0.1).any()


def test_returns_behind_or_missing_are_ignored():
    s, _ = scan_with([(-FRONT - 0.1, 0.0), (0.0, 0.6)])
    assert not intrusions(s, 0.6).any()
    assert intrusions(s, -0.6).any()  # reversing: behind is ahead
    assert not intrusions(Scan(np.full(DEFAULT_LIDAR.n_beams, np.inf)), 0.6).any()


def test_hysteresis_waits_for_hold_time():
    m = SafetyMonitor()
    near, _ = scan_with(beam_point(0.1))
    clear = Scan(np.full(DEFAULT_LIDAR.n_beams, np.inf))
    period = DEFAULT_LIDAR.period
    assert not m.update(Scan(clear.ranges, 0.0), 0.5)
    assert m.update(Scan(near.ranges, 0.1), 0.5) and m.stops == 1
    t = 0.2
    while t < 0.2 + P.hold_time - 1e-9:
        assert m.update(Scan(clear.ranges, t), 0.5)
        assert m.limit(0.5, 0.3) == (0.0, 0.0)
        t += period
    assert m.update(Scan(near.ranges, t), 0.5)  # back inside: the hold starts again
    t0 = t + period
    assert m.update(Scan(clear.ranges, t0), 0.5)
    assert m.update(Scan(clear.ranges, t0 + P.hold_time - period), 0.5)
    assert not m.update(Scan(clear.ranges, t0 + P.hold_time), 0.5)
    assert m.limit(0.5, 0.3) == (0.5, 0.3) and m.stops == 1
    assert m.update(Scan(near.ranges, t0 + P.hold_time + period), 0.5) and m.stops == 2


def test_braking_on_an_intrusion_stops_before_contact():
    """A wall appears; the base at full speed sees it a scan later, brakes at brake_decel after
    the reaction time and must stop short of it."""
    v0 = DEFAULT_BASE.v_max
    m = SafetyMonitor()
    gap = protective_length(v0, P) - 0.01  # the wall just inside the field
    x_wall = FRONT + gap
    x, v, t, dt = 0.0, v0, 0.0, 0.02
    t_seen = None
    while v > 0:
        if t_seen is None and round(t / DEFAULT_LIDAR.period, 6).is_integer():
            s, _ = scan_with(beam_point(x_wall - x - FRONT), t)
            if m.update(s, v):
                t_seen = t
        if t_seen is not None and t - t_seen >= P.reaction_time - DEFAULT_LIDAR.period:
            v = max(v - P.brake_decel * dt, 0.0)
        x += v * dt
        t += dt
    assert x + FRONT < x_wall


def test_the_side_margin_shrinks_with_the_speed():
    """A return 5 cm beside the footprint, just ahead of it: in the field at row speed, out of
    it at a crawl and standing still (the field set for low speed)."""
    y = 0.5 * DEFAULT_BASE.width + 0.05
    s, _ = scan_with([(FRONT + 0.08, -y)])
    assert side_margin(0.0, P) == P.min_side_margin
    assert side_margin(-P.side_margin_speed, P) == side_margin(1.0, P) == P.side_margin
    assert intrusions(s, 0.3).any()
    assert not intrusions(s, 0.02).any() and not intrusions(s, 0.0).any()


def test_clear_speed_is_the_fastest_whose_grown_field_is_clear():
    far, _ = scan_with(beam_point(0.45))
    v = clear_speed(far)
    assert 0.0 < v < DEFAULT_BASE.v_max
    grown = replace(P, margin=P.margin + P.slowdown_band)
    assert not intrusions(far, v, params=grown).any()  # clear at v (the band ahead included) ...
    assert intrusions(far, v + DEFAULT_BASE.v_max / 40, params=grown).any()  # ... not above
    assert clear_speed(scan_with(beam_point(0.1))[0]) == 0.0
    assert clear_speed(Scan(np.full(DEFAULT_LIDAR.n_beams, np.inf))) == DEFAULT_BASE.v_max
    assert clear_speed(scan_with([(-FRONT - 0.1, 0.0)])[0]) == DEFAULT_BASE.v_max  # behind


def test_the_monitor_slows_down_keeping_the_arc_and_still_stops_for_an_intrusion():
    m = SafetyMonitor()
    far, _ = scan_with(beam_point(0.45))
    assert not m.update(far, 0.1)
    v, w = m.limit(0.5, 0.25)
    assert v == pytest.approx(m.v_clear) and w / v == pytest.approx(0.5)
    assert m.limit(-0.3, 0.1) == (-0.3, 0.1)  # reversing: the field ahead does not cap it
    person, _ = scan_with(beam_point(0.2), t=0.1)  # steps into the field at speed
    assert m.update(person, v) and m.stops == 1
    assert m.limit(0.05, 0.0) == (0.0, 0.0)


def test_a_stopped_base_may_back_out_only_if_the_rear_is_clear():
    m = SafetyMonitor()
    front, _ = scan_with(beam_point(0.05))
    assert m.update(front, 0.0) and m.rear_clear and m.side == 0
    assert m.limit(-0.3, 0.2) == (-P.reverse_speed, 0.0)  # straight, at reverse_speed at most
    assert m.limit(0.0, 0.3) == (0.0, 0.0)  # the post at 5 cm is in the ring a turn sweeps
    both, _ = scan_with([*beam_point(0.05), (-FRONT - 0.05, 0.0)])
    assert m.update(Scan(both.ranges, 0.1), 0.0) and not m.rear_clear
    assert m.limit(-0.05, 0.0) == (0.0, 0.0)
    right, _ = scan_with([(FRONT + 0.05, -0.2)])
    m.update(Scan(right.ranges, 0.2), 0.0)
    assert m.side == -1
