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
reversing) out to :math:`D(|v|)`, as wide as the base plus a side margin :math:`m_s(v)` each
side, checked against every return of a :class:`~labkit.mobile.lidar.Scan` in the base frame;
returns behind (or beside) the base do not count, and ``inf`` (no return) is never an intrusion.

The side margin covers how far the base may drift sideways while it brakes, which vanishes
with the speed: it grows linearly from ``min_side_margin`` at standstill to ``side_margin`` at
``side_margin_speed`` and above,

.. math::

    m_s(v) = m_0 + (m_1 - m_0)\,\min\!\left(1, \frac{|v|}{v_s}\right),

as a safety scanner switches to a smaller field set at low speed (and Nav2's collision monitor
keeps its stop polygon near the footprint): a post standing 5-8 cm beside the base must not
hold a base creeping into its stop (it did: the range noise kept such a return flickering
in and out of a fixed-width field, which was never clear for its hold time).

:class:`SafetyMonitor` stops the base the tick a return is in the field, and lets it resume
only when the field has stayed clear for ``hold_time`` (the hysteresis that keeps a person
standing at the field's edge from making the base lurch on and off). Before that, it slows the
base down (Nav2's collision monitor's *slowdown* polygon): :func:`clear_speed` is the fastest
forward speed whose field, grown by ``slowdown_band`` (two sigmas of the range noise), holds
no return, and :meth:`SafetyMonitor.limit` caps the command to it, keeping its arc. Since the
field grows with the speed, a return that comes nearer makes the base slow down smoothly
instead of driving into its field at speed and stopping: a static obstacle beside the path is
passed at a crawl, one on the path is approached until it is ``margin`` ahead. While stopped,
the base may still turn on the spot if the ring it sweeps is clear, or back out straight at up
to ``reverse_speed`` if the field behind it is clear (the recoveries a coordinator runs when
the field holds it too long).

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
    "side_margin",
    "field_box",
    "intrusions",
    "clear_speed",
    "turn_intrusions",
    "SafetyMonitor",
]

#: Slack (s) on comparing clock readings (sums of scan periods are not exact in binary).
TIME_EPS = 1e-9
#: Below this forward speed (m/s) a command is a turn on the spot.
TURN_SPEED_EPS = 1e-6
#: Speeds (as shares of the base's v_max) at which :func:`clear_speed` tries the field.
SPEED_STEPS = 41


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
    #: The side margin at and above ``side_margin_speed`` (m/s), and at standstill.
    side_margin: float = 0.08
    min_side_margin: float = 0.03
    side_margin_speed: float = 0.3
    hold_time: float = 1.0
    #: The slowdown field is the protective field grown by this much (m) ahead and each side
    #: (twice the lidar's range noise).
    slowdown_band: float = 0.03
    #: The fastest a stopped base may back out (m/s), with the field behind it clear.
    reverse_speed: float = 0.1

    def __post_init__(self):
        if (
            self.brake_decel <= 0
            or self.side_margin_speed <= 0
            or not 0 <= self.min_side_margin <= self.side_margin
            or min(self.reaction_time, self.margin, self.hold_time) < 0
            or min(self.slowdown_band, self.reverse_speed) < 0
        ):
            raise ConfigurationError(
                "brake_decel and side_margin_speed must be positive, 0 <= min_side_margin <= "
                f"side_margin, and the times, margins and speeds >= 0, got {self}"
            )


def protective_length(v, params: SafetyParams = SafetyParams()) -> np.ndarray | float:
    """The field's length :math:`D(|v|)` ahead of the footprint (m)."""
    s = np.abs(np.asarray(v, dtype=np.float64))
    d = s * params.reaction_time + s * s / (2.0 * params.brake_decel) + params.margin
    return float(d) if d.ndim == 0 else d


def side_margin(v, params: SafetyParams = SafetyParams()) -> np.ndarray | float:
    """The field's margin :math:`m_s(|v|)` each side of the footprint (m).

    >>> p = SafetyParams(side_margin=0.08, min_side_margin=0.02, side_margin_speed=0.2)
    >>> [round(side_margin(v, p), 3) for v in (0.0, -0.1, 0.5)]
    [0.02, 0.05, 0.08]
    """
    s = np.minimum(np.abs(np.asarray(v, dtype=np.float64)) / params.side_margin_speed, 1.0)
    m = params.min_side_margin + (params.side_margin - params.min_side_margin) * s
    return float(m) if m.ndim == 0 else m


def field_box(
    v: float, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> tuple[float, float, float, float]:
    """The field in the base frame, ``(x0, x1, y0, y1)``: ahead when ``v >= 0``, behind when
    reversing."""
    front = 0.5 * spec.length
    length = protective_length(v, params)
    half_w = 0.5 * spec.width + side_margin(v, params)
    if v >= 0:
        return (front, front + length, -half_w, half_w)
    return (-front - length, -front, -half_w, half_w)


def _returns_B(scan: Scan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scan's returns in the base frame: ``(x, y, ok)``, ``ok`` False where no return."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    a = scan.spec.angles
    mx, my = scan.spec.mount
    ok = np.isfinite(r)
    rr = np.where(ok, r, 0.0)
    return mx + rr * np.cos(a), my + rr * np.sin(a), ok


def intrusions(
    scan: Scan, v: float, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> np.ndarray:
    """Which beams of ``scan`` return from inside the field at speed ``v`` (bool, per beam)."""
    x, y, ok = _returns_B(scan)
    x0, x1, y0, y1 = field_box(v, spec, params)
    return ok & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


def clear_speed(
    scan: Scan, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> float:
    """The fastest forward speed (m/s, at most ``spec.v_max``) whose field grown by
    ``slowdown_band`` ahead and each side holds no return of ``scan``: the slowdown field's
    speed limit (0 if even the standstill's grown field holds one).

    The field grows with the speed, so the speeds that are clear are those below the slowest
    one that is not; they are tried on a grid of :data:`SPEED_STEPS` speeds (vectorised over
    speeds and beams)."""
    x, y, ok = _returns_B(scan)
    x, y = x[ok], y[ok]
    vs = np.linspace(0.0, spec.v_max, SPEED_STEPS)
    b = params.slowdown_band
    front = 0.5 * spec.length
    x1 = front + protective_length(vs, params) + b
    hw = 0.5 * spec.width + side_margin(vs, params) + b
    near = (x >= front) & (x <= x1[-1]) & (np.abs(y) <= hw[-1])  # inside the widest field
    x, y = x[near], y[near]
    hit = ((x[None, :] <= x1[:, None]) & (np.abs(y)[None, :] <= hw[:, None])).any(axis=1)
    if not hit.any():
        return float(spec.v_max)
    first = int(np.argmax(hit))
    return 0.0 if first == 0 else float(vs[first - 1])


def turn_intrusions(
    scan: Scan, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()
) -> np.ndarray:
    """Which beams return from the ring a turn on the spot sweeps: outside the footprint, within
    its circumscribed radius plus ``side_margin`` of the base's centre (bool, per beam)."""
    x, y, ok = _returns_B(scan)
    hl, hw = 0.5 * spec.length, 0.5 * spec.width
    inside = (np.abs(x) <= hl) & (np.abs(y) <= hw)
    return ok & ~inside & (np.hypot(x, y) <= np.hypot(hl, hw) + params.side_margin)


class SafetyMonitor:
    """Stop when a return enters the field; resume when it has been clear for ``hold_time``;
    slow down before that.

    Call :meth:`update` with every scan and the speed the base is moving (or about to move) at;
    :attr:`stopped` says whether the controller must command zero, and :attr:`stops` counts
    how many times it stopped; :attr:`v_clear` is the slowdown field's speed limit
    (:func:`clear_speed`). While stopped, a turn on the spot is still allowed if nothing is
    in the ring it sweeps (:func:`turn_intrusions`, :attr:`turn_clear`): a base facing a post
    at the edge of its field can still turn away from it; so is backing out straight at up to
    ``reverse_speed`` when the field behind the base is clear (:attr:`rear_clear`).
    :attr:`side` is the side (+1 left, -1 right, 0 none) of the returns in the last field that
    stopped or slowed the base, for a recovery that turns away from them.
    """

    def __init__(self, spec: DiffDriveSpec = DEFAULT_BASE, params: SafetyParams = SafetyParams()):
        self.spec, self.params = spec, params
        self.stopped = False
        self.stops = 0
        self.clear_since: float | None = None
        self.turn_clear = True
        self.rear_clear = True
        self.v_clear = float(spec.v_max)
        self.side = 0

    def update(self, scan: Scan, v: float) -> bool:
        """Take one scan at speed ``v``; returns :attr:`stopped`."""
        P = self.params
        inside = intrusions(scan, v, self.spec, P)
        hit = bool(inside.any())
        self.turn_clear = not bool(turn_intrusions(scan, self.spec, P).any())
        self.rear_clear = not bool(intrusions(scan, -P.reverse_speed, self.spec, P).any())
        self.v_clear = clear_speed(scan, self.spec, P)
        if hit or self.v_clear < self.spec.v_max:
            _, y, _ = _returns_B(scan)
            near = inside if hit else intrusions(scan, self.v_clear, self.spec, P)
            self.side = int(np.sign(np.mean(y[near]))) if near.any() else self.side
        t = float(scan.time)
        if hit:
            if not self.stopped:
                self.stops += 1
            self.stopped = True
            self.clear_since = None
        elif self.stopped:
            if self.clear_since is None:
                self.clear_since = t
            if t - self.clear_since >= P.hold_time - TIME_EPS:
                self.stopped = False
                self.clear_since = None
        return self.stopped

    def limit(self, v: float, w: float) -> tuple[float, float]:
        """The twist to command: ``(v, w)`` with a forward ``v`` capped to :attr:`v_clear`
        (``w`` scaled with it: the same arc); while stopped zero, but a turn on the spot
        (``v`` zero) when :attr:`turn_clear`, and backing out straight at up to
        ``reverse_speed`` when :attr:`rear_clear`."""
        if not self.stopped:
            if v > self.v_clear:
                k = self.v_clear / v
                return (self.v_clear, w * k)
            return (v, w)
        if abs(v) <= TURN_SPEED_EPS and self.turn_clear:
            return (0.0, w)
        if v < 0.0 and self.rear_clear:
            return (max(v, -self.params.reverse_speed), 0.0)
        return (0.0, 0.0)
