"""What every scenario shares: the scored trial and the abort that ends a pick.

A scenario (:mod:`labkit.sim.bench`, :mod:`labkit.sim.greenhouse`) runs one pick as a state
machine; a step that cannot go on raises :class:`Abort` with the scenario's own failure, and the
scenario's coordinator turns it into a failed report. The scenario's rig then scores the trial
from the ground truth into a :class:`TrialResult`, one row of ``trials.jsonl``.

>>> from enum import Enum
>>> class Why(str, Enum):
...     LOST = "lost"
>>> try:
...     raise Abort(Why.LOST, "the pepper left the image")
... except Abort as a:
...     a.failure.value, a.detail
('lost', 'the pepper left the image')
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum

__all__ = ["Abort", "TrialResult"]


class Abort(Exception):
    """Ends a pick from deep inside a step: the coordinator turns it into a failed report.

    Parameters
    ----------
    failure : Enum
        The scenario's failure (its own ``Failure`` enum).
    detail : str
        What happened, in words (also the exception's message).
    """

    def __init__(self, failure: Enum, detail: str):
        super().__init__(detail)
        self.failure, self.detail = failure, detail


@dataclass(frozen=True)
class TrialResult:
    """One scored trial (a row of ``trials.jsonl``)."""

    trial: int
    seed: int
    success: bool
    failure: str | None
    move_to_target_s: float | None
    target_to_station_s: float | None
    detail: str = ""
    n_detections: int = 0
    target_kind: str | None = None
    position_error_mm: float | None = None
    sim_time_s: float = 0.0
    wall_time_s: float = field(
        default=0.0, compare=False
    )  # the only field that varies between runs
    states: list = field(default_factory=list)

    def to_json(self) -> dict:
        d = asdict(self)
        return d
