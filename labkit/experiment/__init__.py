"""The 200-trial experiment: Tables 1 and 2 reproduced in simulation, explained and beaten.

``labkit experiment`` runs it; :func:`run` is the same for notebooks (smaller by default).

>>> from labkit.experiment import wilson_interval
>>> [round(v, 3) for v in wilson_interval(189, 200)]
[0.904, 0.969]
"""

from labkit.experiment.runner import (
    PAPER,
    ExperimentConfig,
    load_trials,
    run_experiment,
    trial_seed,
)
from labkit.experiment.stats import wilson_interval

__all__ = [
    "ExperimentConfig",
    "run_experiment",
    "run",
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
    Without ``out`` the results go to a temporary directory.
    """
    import tempfile

    cfg = ExperimentConfig(trials=trials, seed=seed, table1_trials=table1_trials, **config)
    if out is None:
        out = tempfile.mkdtemp(prefix="labkit-experiment-")
    summary = run_experiment(cfg, out, workers=workers, progress=False)
    from pathlib import Path

    return summary, sorted(load_trials(Path(out) / "trials.jsonl"), key=lambda r: r["trial"])
