"""The experiment on Dask: its overhead beside the kit's own pool, and how far it scales.

    python benchmarks/on_dask.py              # the 200-trial experiment twice, then the model
    python benchmarks/on_dask.py --trials 40  # a smaller experiment (Table 1 off)
    python benchmarks/on_dask.py --no-experiment   # only the per-task figures and the model

1. Overhead. The default experiment (200 trials and Table 1's 3 x 20: 260 trials, 4 set-ups) runs
   once in the kit's pool of 2 processes and once on a ``dask scheduler`` with 2 ``dask worker``
   processes on 127.0.0.1 (started before the clock, as a lab's workers are; their start-up is
   timed on its own). Each run's wall time and CPU seconds (this process, the pool's children,
   or the scheduler and worker processes) are printed, and their ratio: on a shared machine the
   CPU figure says what the code costs, the wall figure what the load let it have.
2. Cost per task. 2,000 empty tasks on the same scheduler: the wall time per task (a worker's
   idle gap between two trials: one round trip) and the scheduler's CPU per task (what limits
   how many workers one scheduler can feed).
3. Costs per configuration: one set-up (calibration and template training, on one worker), the
   bytes shipped to each worker, the rig a worker builds from them (its PyBullet world).
4. The model, past this machine: a run of ``n`` trials on ``W`` workers takes
   ``t_setup + t_rig + ceil(n / W) * (t_trial + t_gap)``, and no more than ``1 / c_sched``
   tasks per second get through the scheduler. Printed for one 200-trial point, for a sweep of
   70 such points (7 faults x 5 levels x open/closed: 14,000 trials, points one after another as
   ``labkit sweep`` runs them), and for the 70 points submitted side by side (not built: what
   running a sweep's points at once would give).

No assertions; figures only.
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import shutil
import sys
import tempfile
import time
from pathlib import Path

# the repository on the path, for tests.executor.processes (its dask processes)
_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE.parent))

import numpy as np  # noqa: E402
import psutil  # noqa: E402

#: Seconds the idle cluster's CPU is measured over.
IDLE_S = 10.0
#: Empty tasks timed on the scheduler.
EMPTY_TASKS = 2000
#: Points and trials of the sweep the model is asked about (7 faults x 5 levels x 2 loops).
SWEEP_POINTS, SWEEP_TRIALS = 70, 200
#: Worker counts the model is printed for.
WORKERS = (1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024)


def _cpu(pids) -> float:
    """CPU seconds (user + system, children that were waited for included) of live processes."""
    total = 0.0
    for pid in pids:
        try:
            t = psutil.Process(pid).cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += t.user + t.system + t.children_user + t.children_system
    return total


def _tree(pid: int) -> list[int]:
    p = psutil.Process(pid)
    return [pid] + [c.pid for c in p.children(recursive=True)]


def _self_cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _noop(x):
    return x


def run_local(cfg, out) -> tuple[float, float]:
    from labkit.experiment.runner import run_experiment

    t, c = time.perf_counter(), _self_cpu()
    run_experiment(cfg, out, workers=2, progress=False)
    return time.perf_counter() - t, _self_cpu() - c


def run_dask(cfg, out, address, pids) -> tuple[float, float]:
    from labkit.executor import Where
    from labkit.experiment.runner import run_experiment

    t, c, cw = time.perf_counter(), _self_cpu(), _cpu(pids())
    run_experiment(cfg, out, progress=False, where=Where(scheduler=address))
    return time.perf_counter() - t, _self_cpu() - c + _cpu(pids()) - cw


def trial_times(out) -> np.ndarray:
    from labkit.experiment.store import load_trials

    recs = load_trials(Path(out) / "trials.jsonl")
    return np.array([r["wall_time_s"] for r in recs])


def same_results(a, b) -> bool:
    import json

    from labkit.experiment.store import load_trials

    def recs(out):
        rows = load_trials(Path(out) / "trials.jsonl")
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]

    def summ(out):
        s = json.loads((Path(out) / "summary.json").read_text())
        s.pop("wall_s")
        return s

    return recs(a) == recs(b) and summ(a) == summ(b)


def empty_tasks(address, sched_pid) -> tuple[float, float]:
    """Wall seconds per empty task with 2 workers, and the scheduler's CPU seconds per task."""
    from labkit.executor import Executor, Where

    with Executor(Where(scheduler=address), say=lambda line: None) as ex:
        list(ex.as_completed(_noop, range(50)))  # warm: the function known to the workers
        t, c = time.perf_counter(), _cpu([sched_pid])
        for _ in ex.as_completed(_noop, range(EMPTY_TASKS)):
            pass
        return (time.perf_counter() - t) / EMPTY_TASKS, (_cpu([sched_pid]) - c) / EMPTY_TASKS


def set_up_costs(cfg) -> tuple[float, float, int]:
    """Seconds of one set-up, of one rig built from it, and the bytes shipped per worker."""
    from labkit.experiment.runner import _compute_setup, bench_rig

    inputs = dict(
        calibration_poses=cfg.calibration_poses,
        template_views=cfg.template_views,
        setup_seed=cfg.seed,
        faults=cfg.faults,
    )
    t = time.perf_counter()
    setup = _compute_setup((bench_rig, inputs))
    t_setup = time.perf_counter() - t
    payload = pickle.dumps(
        {"main": dict(setup=setup, inputs=inputs, closed_loop=False, factory=bench_rig)},
        protocol=pickle.HIGHEST_PROTOCOL,
    )
    t = time.perf_counter()
    bench_rig(setup=setup, closed_loop=False, **inputs).close()
    return t_setup, time.perf_counter() - t, len(payload)


def model(n, W, t_setup, t_rig, t_trial, t_gap, c_sched) -> float:
    """Wall seconds of ``n`` trials on ``W`` workers (see the module docstring)."""
    compute = t_setup + t_rig + math.ceil(n / W) * (t_trial + t_gap)
    return max(compute, n * c_sched)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200, help="main-run trials (200: the paper's)")
    ap.add_argument("--no-experiment", action="store_true", help="skip part 1 (the two runs)")
    args = ap.parse_args(argv)

    from labkit.experiment.config import ExperimentConfig
    from tests.executor.processes import dask_processes

    cfg = ExperimentConfig(
        trials=args.trials, table1_trials=20 if args.trials >= 200 else 0, seed=0
    )
    n_trials = sum(n for n, _ in cfg.groups.values())
    tmp = Path(tempfile.mkdtemp(prefix="labkit-bench-dask-"))
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    try:
        t = time.perf_counter()
        with dask_processes(tmp, workers=2) as address:
            t_up = time.perf_counter() - t
            procs = [p for p in psutil.Process().children() if "dask" in " ".join(p.cmdline())]
            sched_pid = next(p.pid for p in procs if "scheduler" in p.cmdline())

            def pids():
                return [q for p in procs for q in _tree(p.pid)]

            print(f"scheduler and 2 workers up in {t_up:.1f} s (once per lab session)")
            c0 = _cpu(pids())
            time.sleep(IDLE_S)
            idle = (_cpu(pids()) - c0) / IDLE_S
            print(
                f"idle: the scheduler, 2 nannies and 2 workers use {idle:.3f} CPU-s per second "
                "of wall time between them (heartbeats, monitors), whatever the work"
            )
            t_trial = None
            if not args.no_experiment:
                print(f"\n1. the experiment: {n_trials} trials, {len(cfg.groups)} set-ups")
                wl, cl = run_local(cfg, tmp / "local")
                wd, cd = run_dask(cfg, tmp / "dask", address, pids)
                print(f"   kit's pool, 2 processes : {wl:6.1f} s wall, {cl:6.1f} CPU-s")
                print(f"   dask, 2 worker processes: {wd:6.1f} s wall, {cd:6.1f} CPU-s")
                print(f"   dask less its idle rate x its wall time: {cd - idle * wd:6.1f} CPU-s")
                print(
                    f"   dask / pool: wall {wd / wl:.3f}, CPU {cd / cl:.3f}, CPU less idle "
                    f"{(cd - idle * wd) / cl:.3f} "
                    f"(goal: wall within 1.10); same records and summary: "
                    f"{same_results(tmp / 'local', tmp / 'dask')}"
                )
                t_trial = float(np.median(trial_times(tmp / "dask")))
            t_gap, c_sched = empty_tasks(address, sched_pid)
            print(
                f"\n2. per task (2,000 empty tasks): {1e3 * t_gap:.2f} ms wall each with 2 "
                f"workers, so a worker's gap between trials is about {2e3 * t_gap:.2f} ms; "
                f"the scheduler's CPU per task {1e3 * c_sched:.2f} ms "
                f"(at most {1 / c_sched:,.0f} tasks/s through one scheduler core)"
            )
        t_setup, t_rig, size = set_up_costs(cfg)
        if t_trial is None:
            t_trial = 0.16  # README: benchmarks/rig.py, one trial on one core
        t_gap_w = 2 * t_gap
        print(
            f"\n3. per configuration: set-up {t_setup:.1f} s (one worker), rig built from it "
            f"{t_rig:.2f} s (every worker), {size / 1e3:.0f} kB shipped to each worker; "
            f"per trial {t_trial:.3f} s (median of the dask run's records)"
        )
        print(
            "\n4. model (this machine's costs; trials/s):\n"
            f"   {'workers':>7} {'one 200-trial point':>20} {'sweep, points in turn':>22} "
            f"{'points side by side':>20}"
        )
        for W in WORKERS:
            one = SWEEP_TRIALS / model(SWEEP_TRIALS, W, t_setup, t_rig, t_trial, t_gap_w, c_sched)
            sweep_s = SWEEP_POINTS * model(
                SWEEP_TRIALS, W, t_setup, t_rig, t_trial, t_gap_w, c_sched
            )
            n_all = SWEEP_POINTS * SWEEP_TRIALS
            # side by side: the 70 set-ups spread over the workers, each worker building one
            # rig per point it takes trials of, then the trials
            rigs = min(SWEEP_POINTS, math.ceil(n_all / W))
            at_once = max(
                t_setup * math.ceil(SWEEP_POINTS / W)
                + rigs * t_rig
                + math.ceil(n_all / W) * (t_trial + t_gap_w),
                n_all * c_sched,
            )
            print(f"   {W:>7} {one:>20.1f} {n_all / sweep_s:>22.1f} {n_all / at_once:>20.1f}")
        half = (t_setup + t_rig) / (t_trial + t_gap_w)
        print(
            f"   a 200-trial point stops gaining at about {SWEEP_TRIALS / half:.0f} workers "
            f"(its set-up and rig cost as much as {half:.0f} trials); 14,000 trials at once are "
            f"held by the scheduler past about {(t_trial + t_gap_w) / c_sched:.0f} workers"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
