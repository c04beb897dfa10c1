r"""The protective field in front of the moving base, as safety laser scanners have (written by
the kit to teach it).

Section 1.2 gives the mobile platform "safety protection with a two-dimensional laser sensor".
A safety scanner watches a *protective field*: a zone in front of the moving base long enough
that the base, braking as soon as anything appears in it, stops before reaching it
(IEC 61496-3, ISO 13855's :math:`S = K T + C`). Its length grows with the speed :math:`v`:

.. math::

    D(v) = \underbrace{v\, t_r}_{\text{reaction}} + \underbrace{\frac{v^2}{2 a_b}}_{\text{braking}}
    + \underbrace{m}_{\text{margin}}

with :math:`t_r` the reaction time (a scan's period to see it plus the controller's latency),
:math:`a_b` the braking deceleration and :math:`m` a margin for the range noise and the
footprint's corners. The field is a rectangle from the footprint's front edge (its rear edge when
reversing) out to :math:`D(|v|)`, as wide as the base plus ``side_margin`` each side, checked
against every return of a :class:`~labkit.mobile.lidar.Scan` in the base frame; returns behind
(or beside) the base do not count, and ``inf`` (no return) is never an intrusion.

:class:`SafetyMonitor` stops the base the tick a return is in the field, and lets it resume
only when the field has stayed clear for ``hold_time`` (the hysteresis that keeps a person
standing at the field's edge from making the base lurch on and off).

References
----------
IEC 61496-3 (active opto-electronic protective devices responsive to diffuse reflection);
ISO 13855 (positioning of safeguards with respect to approach speeds); SICK, *Safety laser
scanners: protective field dimensioning* (application notes).

>>> p = SafetyParams(reaction_time=0.2, brake_decel=1.0, margin=0.1)
>>> round(protective_length(0.5, p), 4)  # 0.1 + 0.125 + 0.1
0.325
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError
from labkit.mobile.lidar import Scan
from labkit.mobile.odometry import DEFAULT_BASE, DiffDriveSpec

__all__ = [
    "SafetyParams",
    "protective_length",
    "field_box",
    "intrusions",
    "turn_intrusions",
    "SafetyMonitor",
]

#: Slack (s) on comparing clock readings (sums of scan periods are not exact in binary).
TIME_EPS = 1e-9
#: Below this forward speed (m/s) a command is a turn on the spot.
TURN_SPEED_EPS = 1e-6


@dataclass(frozen=True)
class SafetyParams:
    """The field's sizing (metres, seconds, m/s^2).

    ``reaction_time`` is one 10 Hz scan to see an intrusion plus one to confirm it (a safety
    scanner's response time) plus the control tick; ``brake_decel`` what the base is
    guaranteed to brake at (below the datasheet's acceleration, for a wet floor).
    """

    reaction_time: float = 0.22
    brake_decel: float = 0.4
    margin: float = 0.15
    side_margin: float = 0.08
    hold_time: float = 1.0

    def __post_init__(self):
        if self.brake_decel <= 0 or min(self.reaction_time, self.margin, self.hold_time) < 0:
            raise ConfigurationError(
                f"brake_decel must be positive and the times and margins >= 0, got {self}"
            )


def protective_length(v, params: SafetyParams = SafetyParams()) -> np.ndarray | float:
    """The field's length :math:`D(|v|)` ahead of the footprint (m)."""
    s = np.abs(np.asarray(v, dtype=np.float64))
    d = s * params.reaction_time + s * s / (2.0 * params.brake_decel) + params.margin
    return float(d) if d.ndim == 0 else d


def field_box(
    v: float, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> tuple[float, float, float, float]:
    """The field in the base frame, ``(x0, x1, y0, y1)``: ahead when ``v >= 0``, behind when
    reversing."""
    front = 0.5 * spec.length
    length = protective_length(v, params)
    half_w = 0.5 * spec.width + params.side_margin
    if v >= 0:
        return (front, front + length, -half_w, half_w)
    return (-front - length, -front, -half_w, half_w)


def intrusions(
    scan: Scan, v: float, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> np.ndarray:
    """Which beams of ``scan`` return from inside the field at speed ``v`` (bool, per beam)."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan.spec.angles
    mx, my = scan.spec.mount
    ok = np.isfinite(r)
    rr = np.where(ok, r, 0.0)
    x, y = mx + rr * np.cos(a), my + rr * np.sin(a)
    x0, x1, y0, y1 = field_box(v, spec, params)
    return ok & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


def turn_intrusions(
    scan: Scan, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> np.ndarray:
    """Which beams return from the ring a turn on the spot sweeps: outside the footprint, within
    its circumscribed radius plus ``side_margin`` of the base's centre (bool, per beam)."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan.spec.angles
    mx, my = scan.spec.mount
    ok = np.isfinite(r)
    rr = np.where(ok, r, 0.0)
    x, y = mx + rr * np.cos(a), my + rr * np.sin(a)
    hl, hw = 0.5 * spec.length, 0.5 * spec.width
    inside = (np.abs(x) <= hl) & (np.abs(y) <= hw)
    return ok & ~inside & (np.hypot(x, y) <= np.hypot(hl, hw) + params.side_margin)


class SafetyMonitor:
    """Stop when a return enters the field; resume when it has been clear for ``hold_time``.

    Call :meth:`update` with every scan and the speed the base is moving (or about to move) at;
    :attr:`stopped` says whether the controller must command zero, and :attr:`stops` counts
    how many times it stopped. While stopped, a turn on the spot is still allowed if nothing is
    in the ring it sweeps (:func:`turn_intrusions`, :attr:`turn_clear`): a base facing a post
    at the edge of its field can still turn away from it.
    """

    def __init__(self, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()):
        self.spec, self.params = spec, params
        self.stopped = False
        self.stops = 0
        self.clear_since: float | None = None
        self.turn_clear = True

    def update(self, scan: Scan, v: float) -> bool:
        """Take one scan at speed ``v``; returns :attr:`stopped`."""
        hit = bool(intrusions(scan, v, self.spec, self.params).any())
        self.turn_clear = not bool(turn_intrusions(scan, self.spec, self.params).any())
        t = float(scan.time)
        if hit:
            if not self.stopped:
                self.stops += 1
            self.stopped = True
            self.clear_since = None
        elif self.stopped:
            if self.clear_since is None:
                self.clear_since = t
            if t - self.clear_since >= self.params.hold_time - TIME_EPS:
                self.stopped = False
                self.clear_since = None
        return self.stopped

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The twist to command: ``(v, w)``, or while stopped zero (a turn on the spot, ``v``
        zero, when :attr:`turn_clear`)."""
        if not self.stopped:
            return (v, w)
        if abs(v) <= TURN_SPEED_EPS and self.turn_clear:
            return (0.0, w)
        return (0.0, 0.0)
