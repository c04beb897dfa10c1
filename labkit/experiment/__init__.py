"""The 200-trial experiment: Tables 1 and 2 reproduced in simulation, explained and beaten.

``labkit experiment`` runs it; :func:`run` is the same for notebooks (smaller by default).

>>> from labkit.experiment import wilson_interval
>>> [round(v, 3) for v in wilson_interval(189, 200)]
[0.904, 0.969]
"""

from labkit.experiment.config import ExperimentConfig, trial_seed
from labkit.experiment.runner import run_experiment
from labkit.experiment.stats import PAPER, summarise, wilson_interval
from labkit.experiment.store import load_trials

__all__ = [
    "ExperimentConfig",
    "run_experiment",
    "run",
    "summarise",
    "trial_seed",
    "load_trials",
    "wilson_interval",
    "PAPER",
]


def run(
    trials: int = 20, seed: int = 0, out=None, workers: int = 1, table1_trials: int = 0, **config
):
    """Run a small experiment and return ``(summary, records)`` -- for notebooks.

    ``config`` takes the other :class:`ExperimentConfig` fields (``closed_loop``, ``faults`` ...).
    Without ``out`` the results go to a temporary directory. ``records`` are the main run's,
    each trial once, sorted by trial.
    """
    import tempfile

    from labkit.experiment.runner import _run

    cfg = ExperimentConfig(trials=trials, seed=seed, table1_trials=table1_trials, **config)
    if out is None:
        out = tempfile.mkdtemp(prefix="labkit-experiment-")
    summary, records = _run(cfg, out, workers=workers, progress=False)
    return summary, records["main"]
