"""The 200-trial experiment of Table 2 (and the four training budgets of Table 1), in parallel,
resumable, and the same whatever the number of workers.

Each trial ``i`` of an experiment with seed ``S`` lays the scene of seed
:func:`~labkit.experiment.config.trial_seed` ``(S, i)``: trial seeds do not depend on the order
in which trials run, so one worker and two give the same trials, and so do the kit's pool, a
Dask ``LocalCluster`` and a Dask scheduler's workers on other machines (``where``, see
:mod:`labkit.executor`). The rigs' set-ups (calibration with the gripper's marker, template
training) are computed first, once each, on a worker, and shipped once to every worker (not with
each trial); each worker builds its rig from them on its first trial.

A trial that kills its Dask worker (a crash in C code, the out-of-memory killer) runs again on
another; one that kills a second worker is recorded as ``error`` with the reason
(:class:`labkit.executor.WorkerDied`) and the run goes on.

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

import contextlib
import threading
import time
import traceback
from functools import partial
from pathlib import Path

import numpy as np

from labkit.errors import ConfigurationError
from labkit.executor import Executor, Where, WorkerDied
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


# -- the worker side ------------------------------------------------------------------------------
#: (shared token, group, thread) -> rig, in each worker process: one world per thread (a Dask
#: worker may run several threads), built on the worker's first trial of that group.
_RIGS: dict = {}


def _rig(shared: dict, token: str, group: str):
    thread = threading.get_ident()
    key = (token, group, thread)
    if key not in _RIGS:
        # this thread's rigs of earlier runs (the points of a sweep before this one) are done
        for old in [k for k in _RIGS if k[2] == thread and k[0] != token]:
            _RIGS.pop(old).close()
        g = shared[group]
        _RIGS[key] = g["factory"](setup=g["setup"], closed_loop=g["closed_loop"], **g["inputs"])
    return _RIGS[key]


def _release_rigs(token: str) -> None:
    """Close this worker's rigs of one run (each removes its temporary directory and
    disconnects from PyBullet): the run let go of its set-ups, or the worker is exiting."""
    for key in [k for k in _RIGS if k[0] == token]:
        _RIGS.pop(key).close()


def _error_record(i: int, seed: int, detail: str, tb: str, wall_s: float) -> dict:
    """The record of a trial whose code raised or whose worker died: ``failure == "error"``."""
    return dict(
        trial=i,
        seed=seed,
        success=False,
        failure=ERROR,
        move_to_target_s=None,
        target_to_station_s=None,
        detail=detail[:500],
        n_detections=0,
        target_kind=None,
        position_error_mm=None,
        sim_time_s=0.0,
        wall_time_s=wall_s,
        traceback=tb,
    )


def _died_record(i: int, seed: int, died: WorkerDied) -> dict:
    """The record of a trial that killed its workers (a crash no Python code could catch):
    ``error``, with the reason where a traceback would be."""
    detail = f"{type(died).__name__}: {died.reason}"
    return _error_record(i, seed, detail, f"(no Python traceback) {detail}\n", 0.0)


def _run_task(shared: dict, task):
    """Run one trial; whatever its code raises becomes an error record, not a lost worker."""
    token, group, i, seed = task
    t0 = time.perf_counter()
    try:
        rec = _rig(shared, token, group).run_trial(seed, trial=i).to_json()
        rec.pop("states", None)
        why = check_record(rec)
        if why is None and (rec["trial"], rec["seed"]) != (i, seed):
            why = f"it is trial {rec['trial']} seed {rec['seed']}, expected trial {i} seed {seed}"
        if why is not None:
            raise RuntimeError(f"run_trial returned a record that is not valid: {why}")
    except Exception as exc:  # a kit bug: recorded, and the other trials go on
        detail = f"{type(exc).__name__}: {exc}"
        tb = "".join(traceback.format_exception(exc))
        rec = _error_record(i, seed, detail, tb, time.perf_counter() - t0)
    return group, rec


def _compute_setup(job):
    """A rig's set-up (calibration, templates), in a worker: computed once per group."""
    factory, inputs = job
    rig = factory(setup=None, closed_loop=False, **inputs)
    try:
        return rig.setup_result
    finally:
        rig.close()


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


# -- the driver ------------------------------------------------------------------------------------
def run_experiment(
    config: ExperimentConfig,
    out,
    workers: int | None = None,
    progress: bool = True,
    rig_factory=None,
    where: Where | None = None,
) -> dict:
    """Run (or resume) the experiment into directory ``out``; returns the summary (also written).

    Parameters
    ----------
    config : ExperimentConfig
    out : path
        Results directory; created if needed. One that holds records must hold them for the
        same configuration, and only one run may use it at a time.
    workers : int, optional
        Worker processes of the kit's own pool (default: the number of cores). ``1`` runs in
        this process. The same as ``where=Where(workers=...)``.
    progress : bool
        Show a progress bar (tqdm) on stderr (and the Dask dashboard's address, when up).
    rig_factory : callable, optional
        Makes the rigs (default :func:`bench_rig`); see there.
    where : labkit.executor.Where or labkit.executor.Executor, optional
        Where the trials run: the kit's pool, a Dask ``LocalCluster`` or a running scheduler's
        workers (an open :class:`~labkit.executor.Executor` is used and left open, so that
        several experiments share its workers). The records and the summary are the same
        wherever they ran.

    Returns
    -------
    dict
        The summary (``summary.json``): Table 2's counts over the trials that ran to a result,
        ``errors`` (trials whose code raised or that killed their workers), Table 1's rows, the
        failures.
    """
    return _run(config, out, workers, progress, rig_factory, where)[0]


def _where(workers, where) -> Where | Executor:
    if where is None:
        return Where(workers=None if workers is None else _count("workers", workers, 1))
    if not isinstance(where, (Where, Executor)):
        raise ConfigurationError(
            f"where must be a labkit.executor.Where or Executor, got {type(where).__name__}"
        )
    if workers is not None:
        raise ConfigurationError("give workers or where, not both (Where(workers=N) is both)")
    return where


@contextlib.contextmanager
def _executor(where: Where | Executor, tasks: int):
    """An executor for ``tasks`` tasks: ``where`` itself if it is one (the caller's, left
    open: a sweep's points share one), else a new one closed at the end."""
    if isinstance(where, Executor):
        yield where
        return
    with Executor(where, tasks=tasks) as ex:
        yield ex


def _run(
    config, out, workers=None, progress=True, rig_factory=None, where=None
) -> tuple[dict, dict]:
    """:func:`run_experiment`, also returning the records (group -> records sorted by trial)."""
    from tqdm import tqdm

    if not isinstance(config, ExperimentConfig):
        raise ConfigurationError(f"config must be an ExperimentConfig, got {type(config).__name__}")
    where = _where(workers, where)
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
            with _executor(where, max(len(need), len(tasks))) as ex:
                results = ex.map(_compute_setup, [(factory, inputs[g]) for g in need], name="setup")
                for g, s in zip(need, results):
                    if isinstance(s, WorkerDied):
                        raise RuntimeError(f"the set-up of {g} could not run: {s.reason}")
                    setups[g] = dict(inputs=inputs[g], **_setup_json(s))
                store.write_setups({g: setups[g] for g in groups})
                if tasks:
                    # each set-up computed once, shipped once to every worker (not per trial)
                    ref = ex.share(
                        {
                            g: dict(
                                setup=s,
                                inputs=inputs[g],
                                closed_loop=config.closed_loop,
                                factory=factory,
                            )
                            for g, s in zip(need, results)
                            if g in busy
                        },
                        release=_release_rigs,
                    )
                    work = [(ref.token, g, i, sd) for g, i, sd in tasks]
                    bar = tqdm(
                        total=len(tasks),
                        desc="trials",
                        unit="trial",
                        disable=not progress,
                        smoothing=0.1,
                    )
                    try:
                        for k, res in ex.as_completed(_run_task, work, ref, name="trial"):
                            if isinstance(res, WorkerDied):
                                g, i, sd = tasks[k]
                                res = g, _died_record(i, sd, res)
                            g, rec = res
                            store.append(g, rec)
                            done[g][rec["trial"]] = rec
                            bar.update(1)
                    finally:
                        bar.close()
                        ex.unshare(ref)
                    store.finish()
        records = {g: [done[g][i] for i in sorted(done[g])] for g in groups}
        summary = summarise(config, records, setups, time.perf_counter() - t0)
        store.write_summary(summary)
        write_report(out, summary, records["main"])
    return summary, records
