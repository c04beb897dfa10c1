"""What decides an experiment's results: :class:`ExperimentConfig`, the trial seeds, the faults.

A configuration is checked once, when it is made: every count is an integer in its range, every
fault level a finite number the rig accepts. Nothing is written before that (``labkit experiment
--pixel-noise nan`` is refused before its results directory exists), and a configuration is
stored canonically (a fault at its default level is the same as no fault), so the same command
always finds its own results again.

The faults a class can vary are listed once, in the rig's registry
(:data:`labkit.sim.bench.faults.FAULTS`); the command-line options, their help, the sweep's
choices and the report's labels are all made from it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.sim.bench.faults import FAULTS, Faults

__all__ = [
    "ExperimentConfig",
    "trial_seed",
    "with_faults",
    "fault_specs",
    "fault_spec",
    "fault_label",
    "flag_name",
    "is_count",
    "MIN_CALIBRATION_POSES",
]

#: Fewest marker views an eye-to-hand calibration can be solved from.
MIN_CALIBRATION_POSES = 6


def fault_specs() -> tuple:
    """The rig's fault registry: one :class:`~labkit.sim.bench.faults.FaultSpec` per
    :class:`~labkit.sim.bench.faults.Faults` field."""
    return FAULTS


def flag_name(spec) -> str:
    """The fault's name on the command line without its dashes (``calib-deg``): the sweep's."""
    return spec.flag.removeprefix("--")


def fault_spec(key: str):
    """The registry entry of a fault, by its field name (``calib_deg``) or flag (``calib-deg``)."""
    for spec in FAULTS:
        if key == spec.name or key.removeprefix("--") == flag_name(spec):
            return spec
    known = ", ".join(flag_name(spec) for spec in FAULTS)
    raise ConfigurationError(f"unknown fault {key!r}; the faults are {known}")


def is_count(spec) -> bool:
    """Is this fault a count (an integer level), not a continuous one?"""
    return spec.kind is int


def fault_label(name: str, value) -> str:
    """``"camera pose error (deg) = 4"``: a fault's level in words, for reports.

    >>> fault_label("calib_deg", 4.0)
    'camera pose error (deg) = 4'
    """
    return f"{fault_spec(name).label} = {value:g}"


def _fault_defaults() -> dict:
    return {f.name: f.default for f in dataclasses.fields(Faults)}


def _canonical_faults(faults) -> dict:
    """``faults`` checked (known names, finite numbers, counts integral) and stripped of the
    entries at their default level, in the registry's order."""
    if not isinstance(faults, dict):
        raise ConfigurationError(
            f"faults must be a dict of fault levels, got {type(faults).__name__}"
        )
    specs = {spec.name: spec for spec in FAULTS}
    unknown = sorted(set(faults) - set(specs))
    if unknown:
        raise ConfigurationError(f"unknown fault(s) {unknown}; faults are {sorted(specs)}")
    defaults = _fault_defaults()
    out = {}
    for name, spec in specs.items():
        if name not in faults or faults[name] is None:
            continue
        v = faults[name]
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise ConfigurationError(f"fault {name} ({spec.flag}) must be a number, got {v!r}")
        if not math.isfinite(v):
            raise ConfigurationError(
                f"fault {name} ({spec.flag}) must be a finite number, got {v!r}; give a level "
                f"such as {spec.levels[-1]:g}"
            )
        if is_count(spec):
            if v != int(v):
                raise ConfigurationError(f"fault {name} ({spec.flag}) is a count, got {v!r}")
            v = int(v)
        else:
            v = float(v)
        if v != defaults[name]:
            out[name] = v
    Faults(**out)  # the rig's own range checks
    return out


def _count(name: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]``, or a ConfigurationError that says so."""
    whole = isinstance(value, numbers.Integral) or (
        isinstance(value, numbers.Real) and math.isfinite(value) and value == int(value)
    )
    if isinstance(value, (bool, np.bool_)) or not whole:
        raise ConfigurationError(f"{name} must be a whole number, got {value!r}")
    value = int(value)
    if value < low or (high is not None and value > high):
        span = f">= {low}" if high is None else f"in {low}..{high}"
        raise ConfigurationError(f"{name} must be {span}, got {value}")
    return value


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that decides an experiment's results (the number of workers does not).

    Attributes
    ----------
    scenario : str
        The scenario; the experiment runs the bench (section 4.1).
    trials : int
        Trials of the main run (Table 2).
    seed : int
        Experiment seed: scenes, calibration poses and fault draws follow from it.
    calibration_poses : int
        Marker views of the main rig's eye-to-hand calibration.
    template_views : int
        Example views per class for template training.
    table1_budgets : tuple of int
        Calibration budgets (marker views) of Table 1's four rows; the paper's "training time".
    table1_trials : int
        Trials per Table 1 row (the first trials of the main run's scenes; 0 skips Table 1).
    closed_loop : bool
        Close the loop on the image before each grasp.
    faults : dict
        :class:`labkit.sim.bench.faults.Faults` fields; a fault at its default level is dropped.

    Examples
    --------
    >>> ExperimentConfig(faults={"calib_deg": 0.0}).faults
    {}
    >>> ExperimentConfig(faults={"pixel_noise": float("nan")})
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: fault pixel_noise (--pixel-noise) must be a finite number, ...
    """

    scenario: str = "bench"
    trials: int = 200
    seed: int = 0
    calibration_poses: int = 24
    template_views: int = 4
    table1_budgets: tuple = (6, 12, 24, 48)
    table1_trials: int = 20
    closed_loop: bool = False
    faults: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.scenario != "bench":
            raise ConfigurationError(
                f"scenario {self.scenario!r}: the experiment runs the bench scenario"
            )
        put = object.__setattr__
        put(self, "seed", as_seed(self.seed))
        put(self, "trials", _count("trials", self.trials, 1))
        put(self, "table1_trials", _count("table1_trials", self.table1_trials, 0, self.trials))
        put(
            self,
            "calibration_poses",
            _count("calibration_poses", self.calibration_poses, MIN_CALIBRATION_POSES),
        )
        put(self, "template_views", _count("template_views", self.template_views, 1))
        budgets = tuple(
            _count("every Table 1 budget (marker views)", b, MIN_CALIBRATION_POSES)
            for b in self.table1_budgets
        )
        if not budgets:
            raise ConfigurationError("table1_budgets needs at least one budget")
        put(self, "table1_budgets", budgets)
        if not isinstance(self.closed_loop, (bool, np.bool_)):
            raise ConfigurationError(f"closed_loop must be True or False, got {self.closed_loop!r}")
        put(self, "closed_loop", bool(self.closed_loop))
        put(self, "faults", _canonical_faults(self.faults))

    def to_json(self) -> dict:
        """The configuration as ``config.json`` stores it."""
        d = asdict(self)
        d["table1_budgets"] = list(self.table1_budgets)
        return d

    @property
    def groups(self) -> dict:
        """Record group -> ``(trials, marker views)``: the main run, then Table 1's other rigs."""
        out = {"main": (self.trials, self.calibration_poses)}
        if self.table1_trials:
            for b in self.table1_budgets:
                if b != self.calibration_poses:
                    out[f"poses_{b:02d}"] = (self.table1_trials, b)
        return out


def trial_seed(seed: int, i: int) -> int:
    """The scene seed of trial ``i`` of an experiment with seed ``seed`` (independent of order).

    >>> trial_seed(0, 0) == trial_seed(0, 0), trial_seed(0, 0) != trial_seed(0, 1)
    (True, True)
    """
    ss = np.random.SeedSequence([as_seed(seed), as_seed(i, "i")])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def with_faults(config: ExperimentConfig, **faults) -> ExperimentConfig:
    """A copy of ``config`` with fault fields set (for sweeps)."""
    return replace(config, faults={**config.faults, **faults})
