"""The 200-trial experiment of Table 2 (and the four training budgets of Table 1), in parallel,
resumable, and the same whatever the number of workers.

Each trial ``i`` of an experiment with seed ``S`` lays the scene of seed
:func:`~labkit.experiment.config.trial_seed` ``(S, i)``: trial seeds do not depend on the order
in which trials run, so one worker and two give the same trials. The rigs' set-ups (calibration
with the gripper's marker, template training) are computed first, once each, in the worker pool,
and handed to every worker.

Records go to the results directory (:class:`~labkit.experiment.store.ResultsStore`) one line
per trial as it finishes. Run the same command again after an interruption (Ctrl-C, a kill, a
power cut) and only the missing trials run; damaged lines are set aside and their trials run
again. The summary and report are written once, at the end, from the sorted records, so they are
the same as an uninterrupted run's.

A trial whose code raises (a kit bug, not a physical failure of the pick) is recorded with
``failure == "error"`` and its traceback; the other trials go on. Such trials are not counted as
picks (they are left out of the success rate's denominator and reported on a line of their own),
and each later run of the same command runs them once more (a fixed bug then gives their real
result, and a transient one -- a worker out of memory -- does not stay in the results).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import signal
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import partial
from multiprocessing import util as mp_util
from pathlib import Path

import numpy as np

from labkit.errors import ConfigurationError
from labkit.experiment.config import ExperimentConfig, _count, trial_seed, with_faults
from labkit.experiment.report import write_report
from labkit.experiment.stats import PAPER, summarise
from labkit.experiment.store import ERROR, ResultsStore, check_record, is_error, load_trials

__all__ = [
    "ExperimentConfig",
    "trial_seed",
    "run_experiment",
    "summarise",
    "load_trials",
    "bench_rig",
    "with_faults",
    "PAPER",
]


def bench_rig(*, setup=None, calibration_poses, template_views, setup_seed, faults, closed_loop):
    """The rigs the experiment runs: a :class:`labkit.sim.bench.rig.BenchRig` (the default
    ``rig_factory`` of :func:`run_experiment`; a test passes a factory of fake rigs instead).

    A factory takes these keywords and returns an object with ``setup_result`` (a
    :class:`~labkit.sim.bench.rig.RigSetup`), ``run_trial(seed, trial=i)`` (returning an object with
    ``to_json()``) and ``close()``; it must be picklable (a module-level function), since the
    workers build their own rigs.
    """
    from labkit.sim.bench.faults import Faults
    from labkit.sim.bench.rig import BenchRig

    return BenchRig(
        setup=setup,
        calibration_poses=calibration_poses,
        template_views=template_views,
        setup_seed=setup_seed,
        faults=Faults(**faults),
        closed_loop=closed_loop,
    )


# -- the worker side -------------------------------------------------------------------------------
_FACTORY = [bench_rig]
_RIGS: dict = {}
_GROUPS: dict = {}


def _init_worker(factory) -> None:
    """Initialise a pool worker: its rig factory, and its rigs closed when it exits."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _FACTORY[0] = factory
    # run when the worker leaves normally (the pool is shut down, not terminated): each rig
    # removes its temporary directory and disconnects from PyBullet
    mp_util.Finalize(None, _close_rigs, exitpriority=10)


def _groups(path: str) -> dict:
    if path not in _GROUPS:
        with open(path, "rb") as fh:
            _GROUPS[path] = pickle.load(fh)
    return _GROUPS[path]


def _rig(path: str, group: str):
    key = (path, group)
    if key not in _RIGS:
        g = _groups(path)[group]
        _RIGS[key] = _FACTORY[0](setup=g["setup"], closed_loop=g["closed_loop"], **g["inputs"])
    return _RIGS[key]


def _error_record(i: int, seed: int, exc: BaseException, wall_s: float) -> dict:
    """The record of a trial whose code raised: ``failure == "error"`` with the traceback."""
    return dict(
        trial=i,
        seed=seed,
        success=False,
        failure=ERROR,
        move_to_target_s=None,
        target_to_station_s=None,
        detail=f"{type(exc).__name__}: {exc}"[:500],
        n_detections=0,
        target_kind=None,
        position_error_mm=None,
        sim_time_s=0.0,
        wall_time_s=wall_s,
        traceback="".join(traceback.format_exception(exc)),
    )


def _run_task(task):
    """Run one trial; whatever its code raises becomes an error record, not a lost worker."""
    path, group, i, seed = task
    t0 = time.perf_counter()
    try:
        rec = _rig(path, group).run_trial(seed, trial=i).to_json()
        rec.pop("states", None)
        why = check_record(rec)
        if why is None and (rec["trial"], rec["seed"]) != (i, seed):
            why = f"it is trial {rec['trial']} seed {rec['seed']}, expected trial {i} seed {seed}"
        if why is not None:
            raise RuntimeError(f"run_trial returned a record that is not valid: {why}")
    except Exception as exc:  # a kit bug: recorded, and the other trials go on
        rec = _error_record(i, seed, exc, time.perf_counter() - t0)
    return group, rec


def _compute_setup(inputs: dict):
    rig = _FACTORY[0](setup=None, closed_loop=False, **inputs)
    try:
        return rig.setup_result
    finally:
        rig.close()


def _close_rigs() -> None:
    while _RIGS:
        _RIGS.popitem()[1].close()
    _GROUPS.clear()


def _setup_json(s) -> dict:
    return dict(
        calibration_poses=int(s.calibration_poses),
        markers_seen=int(s.markers_seen),
        reprojection_rms_px=float(s.reprojection_rms_px),
        calibration_sim_s=float(s.calibration_sim_s),
        training_sim_s=float(s.training_sim_s),
        T_BC_error_mm=float(s.T_BC_error_mm),
        T_BC_error_deg=float(s.T_BC_error_deg),
        T_BC=np.asarray(s.T_BC, dtype=np.float64).tolist(),
    )


def _completed(pool: ProcessPoolExecutor, work: list):
    futures = [pool.submit(_run_task, w) for w in work]
    for f in as_completed(futures):
        yield f.result()


# -- the driver ------------------------------------------------------------------------------------
def run_experiment(
    config: ExperimentConfig,
    out,
    workers: int | None = None,
    progress: bool = True,
    rig_factory=None,
) -> dict:
    """Run (or resume) the experiment into directory ``out``; returns the summary (also written).

    Parameters
    ----------
    config : ExperimentConfig
    out : path
        Results directory; created if needed. One that holds records must hold them for the
        same configuration, and only one run may use it at a time.
    workers : int, optional
        Worker processes (default: the number of cores). ``1`` runs in this process.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    rig_factory : callable, optional
        Makes the rigs (default :func:`bench_rig`); see there.

    Returns
    -------
    dict
        The summary (``summary.json``): Table 2's counts over the trials that ran to a result,
        ``errors`` (trials whose code raised), Table 1's rows, the failures.
    """
    return _run(config, out, workers, progress, rig_factory)[0]


def _run(config, out, workers=None, progress=True, rig_factory=None) -> tuple[dict, dict]:
    """:func:`run_experiment`, also returning the records (group -> records sorted by trial)."""
    from tqdm import tqdm

    if not isinstance(config, ExperimentConfig):
        raise ConfigurationError(f"config must be an ExperimentConfig, got {type(config).__name__}")
    workers = _count("workers", workers if workers is not None else os.cpu_count() or 1, 1)
    factory = rig_factory or bench_rig
    out = Path(out)
    t0 = time.perf_counter()
    groups = config.groups
    store = ResultsStore(
        out,
        config.to_json(),
        {g: n for g, (n, _) in groups.items()},
        seed_of=partial(trial_seed, config.seed),
    )
    with store:
        store.check_config()
        done = {g: store.load(g) for g in groups}
        tasks = [
            (g, i, trial_seed(config.seed, i))
            for g, (n, _) in groups.items()
            for i in range(n)
            if i not in done[g] or is_error(done[g][i])
        ]
        inputs = {
            g: dict(
                calibration_poses=poses,
                template_views=config.template_views,
                setup_seed=config.seed,
                faults=config.faults,
            )
            for g, (_, poses) in groups.items()
        }
        setups = store.read_setups(inputs)
        busy = {g for g, _, _ in tasks}
        need = [g for g in groups if g in busy or g not in setups]
        if need:
            n_proc = min(workers, max(len(need), len(tasks)))
            pool = None
            if n_proc > 1:  # a fresh interpreter per worker: no PyBullet state is shared
                pool = ProcessPoolExecutor(
                    n_proc,
                    mp_context=mp.get_context("spawn"),
                    initializer=_init_worker,
                    initargs=(factory,),
                )
            else:
                _FACTORY[0] = factory
            groups_path = out / ".setups.pkl"
            try:
                args = [inputs[g] for g in need]
                results = list((pool.map if pool else map)(_compute_setup, args))
                for g, s in zip(need, results):
                    setups[g] = dict(inputs=inputs[g], **_setup_json(s))
                store.write_setups({g: setups[g] for g in groups})
                if tasks:
                    with open(groups_path, "wb") as fh:
                        pickle.dump(
                            {
                                g: dict(setup=s, inputs=inputs[g], closed_loop=config.closed_loop)
                                for g, s in zip(need, results)
                                if g in busy
                            },
                            fh,
                        )
                    work = [(str(groups_path), g, i, sd) for g, i, sd in tasks]
                    stream = _completed(pool, work) if pool else map(_run_task, work)
                    bar = tqdm(
                        total=len(tasks),
                        desc="trials",
                        unit="trial",
                        disable=not progress,
                        smoothing=0.1,
                    )
                    try:
                        for g, rec in stream:
                            store.append(g, rec)
                            done[g][rec["trial"]] = rec
                            bar.update(1)
                    finally:
                        bar.close()
                    store.finish()
            finally:
                if pool is not None:  # let running trials end, so each worker closes its rigs
                    pool.shutdown(wait=True, cancel_futures=True)
                _close_rigs()
                _FACTORY[0] = bench_rig
                groups_path.unlink(missing_ok=True)
        records = {g: [done[g][i] for i in sorted(done[g])] for g in groups}
        summary = summarise(config, records, setups, time.perf_counter() - t0)
        store.write_summary(summary)
        write_report(out, summary, records["main"])
    return summary, records
