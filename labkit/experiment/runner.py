"""The 200-trial experiment of Table 2 (and the four training budgets of Table 1), in parallel,
resumable, and the same whatever the number of workers.

Each trial ``i`` of an experiment with seed ``S`` lays the scene of seed
:func:`trial_seed` ``(S, i)``: trial seeds do not depend on the order in which trials run, so one
worker and two give the same trials. The rigs' set-ups (calibration with the gripper's marker,
template training) are computed first, once each, in the worker pool, and handed to every worker.

Results are appended to ``DIR/trials.jsonl`` (and ``DIR/table1/poses_NN.jsonl``) one line per
trial as it finishes. Run the same command again after an interruption (Ctrl-C, a kill, a power
cut) and only the missing trials run; a half-written last line is discarded. The summary and
report are written from the sorted records, so they are the same as an uninterrupted run's.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.experiment.stats import wilson_interval

__all__ = ["ExperimentConfig", "trial_seed", "run_experiment", "summarise", "load_trials", "PAPER"]

#: The paper's numbers (Tables 1 and 2), for comparison only: nothing is computed from them.
PAPER = {
    "table2": {"trials": 200, "completed": 189, "success_rate": 0.945},
    "table1": [
        {"training_min": 5, "move_to_target_s": 5.250, "target_to_station_s": 3.333},
        {"training_min": 13, "move_to_target_s": 5.412, "target_to_station_s": 3.273},
        {"training_min": 30, "move_to_target_s": 5.715, "target_to_station_s": 3.162},
        {"training_min": 54, "move_to_target_s": 5.615, "target_to_station_s": 3.214},
    ],
}


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything that decides an experiment's results (the number of workers does not).

    Attributes
    ----------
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
        :class:`labkit.sim.bench.faults.Faults` fields.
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
        from labkit.sim.bench.faults import Faults

        if self.scenario != "bench":
            raise ConfigurationError(
                f"scenario {self.scenario!r}: the experiment runs the bench scenario"
            )
        as_seed(self.seed)
        if self.trials < 1:
            raise ConfigurationError(f"trials must be >= 1, got {self.trials}")
        if self.table1_trials < 0 or self.table1_trials > self.trials:
            raise ConfigurationError(
                f"table1_trials must be in 0..trials, got {self.table1_trials}"
            )
        if any(b < 6 for b in self.table1_budgets) or self.calibration_poses < 6:
            raise ConfigurationError("every calibration budget needs at least 6 marker views")
        import dataclasses

        names = {f.name for f in dataclasses.fields(Faults)}
        unknown = sorted(set(self.faults) - names)
        if unknown:
            raise ConfigurationError(f"unknown fault(s) {unknown}; faults are {sorted(names)}")
        Faults(**self.faults)  # validates the values
        object.__setattr__(self, "table1_budgets", tuple(int(b) for b in self.table1_budgets))

    def to_json(self) -> dict:
        d = asdict(self)
        d["table1_budgets"] = list(self.table1_budgets)
        return d


def trial_seed(seed: int, i: int) -> int:
    """The scene seed of trial ``i`` of an experiment with seed ``seed`` (independent of order).

    >>> trial_seed(0, 0) == trial_seed(0, 0), trial_seed(0, 0) != trial_seed(0, 1)
    (True, True)
    """
    return int(
        np.random.SeedSequence([as_seed(seed), as_seed(i, "i")]).generate_state(1, dtype=np.uint32)[
            0
        ]
    )


# -- the worker side -------------------------------------------------------------------------------
_RIGS: dict = {}
_GROUPS: dict = {}


def _groups(path: str) -> dict:
    if path not in _GROUPS:
        import pickle

        with open(path, "rb") as fh:
            _GROUPS[path] = pickle.load(fh)
    return _GROUPS[path]


def _rig(path: str, group: str):
    from labkit.sim.bench.faults import Faults
    from labkit.sim.bench.rig import BenchRig

    key = (path, group)
    if key not in _RIGS:
        g = _groups(path)[group]
        _RIGS[key] = BenchRig(
            setup=g["setup"],
            faults=Faults(**g["faults"]),
            closed_loop=g["closed_loop"],
            calibration_poses=g["poses"],
            setup_seed=g["setup_seed"],
        )
    return _RIGS[key]


def _run_task(task):
    path, group, i, seed = task
    res = _rig(path, group).run_trial(seed, trial=i).to_json()
    res.pop("states", None)
    return group, res


def _compute_setup(args):
    from labkit.sim.bench.faults import Faults
    from labkit.sim.bench.rig import BenchRig

    poses, views, setup_seed, faults = args
    with BenchRig(
        calibration_poses=poses,
        template_views=views,
        setup_seed=setup_seed,
        faults=Faults(**faults),
    ) as rig:
        return rig.setup_result


def _close_rigs() -> None:
    for rig in _RIGS.values():
        rig.close()
    _RIGS.clear()
    _GROUPS.clear()


# -- files -------------------------------------------------------------------------------------------
def load_trials(path: Path) -> list[dict]:
    """Records of a ``trials.jsonl``; a torn last line (a run killed mid-write) is dropped and cut off."""
    path = Path(path)
    if not path.exists():
        return []
    good, size = [], 0
    with open(path, "rb") as fh:
        for raw in fh:
            try:
                rec = json.loads(raw)
            except json.JSONDecodeError:
                break
            if not raw.endswith(b"\n"):
                break
            good.append(rec)
            size += len(raw)
    if size != path.stat().st_size:
        with open(path, "r+b") as fh:
            fh.truncate(size)
    seen, out = set(), []
    for r in good:  # each trial once, whatever happened
        if r["trial"] not in seen:
            seen.add(r["trial"])
            out.append(r)
    return out


def _check_config(out: Path, config: ExperimentConfig) -> None:
    cfg_path = out / "config.json"
    want = config.to_json()
    if cfg_path.exists():
        have = json.loads(cfg_path.read_text())
        if have != want:
            diff = {k: (have.get(k), want.get(k)) for k in want if have.get(k) != want.get(k)}
            raise ConfigurationError(
                f"{out} holds results of another configuration (differs in {diff}); choose another --out "
                "or delete that directory"
            )
    else:
        out.mkdir(parents=True, exist_ok=True)
        cfg_path.write_text(json.dumps(want, indent=2) + "\n")


# -- the driver ----------------------------------------------------------------------------------------
def run_experiment(
    config: ExperimentConfig, out, workers: int | None = None, progress: bool = True
) -> dict:
    """Run (or resume) the experiment into directory ``out``; returns the summary (also written).

    Parameters
    ----------
    config : ExperimentConfig
    out : path
        Results directory; created if needed. An existing one must hold the same configuration.
    workers : int, optional
        Worker processes (default: the number of cores). ``1`` runs in this process.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    """
    from tqdm import tqdm

    out = Path(out)
    _check_config(out, config)
    workers = max(1, int(workers or os.cpu_count() or 1))
    t0 = time.perf_counter()
    paths = {"main": out / "trials.jsonl"}
    budgets = (
        [b for b in config.table1_budgets if b != config.calibration_poses]
        if config.table1_trials
        else []
    )
    for b in budgets:
        paths[f"poses_{b:02d}"] = out / "table1" / f"poses_{b:02d}.jsonl"
    n_of = {"main": config.trials, **{f"poses_{b:02d}": config.table1_trials for b in budgets}}
    poses_of = {"main": config.calibration_poses, **{f"poses_{b:02d}": b for b in budgets}}
    done = {g: load_trials(p) for g, p in paths.items()}
    tasks = []
    for g, n in n_of.items():
        have = {r["trial"] for r in done[g]}
        tasks += [(g, i, trial_seed(config.seed, i)) for i in range(n) if i not in have]

    setups_path = out / "setups.json"
    need = sorted({g for g, _, _ in tasks})
    if tasks:
        import pickle

        ctx = mp.get_context("spawn")  # a fresh interpreter per worker: no PyBullet state is shared
        pool = None if workers == 1 else ctx.Pool(workers)
        try:
            args = [(poses_of[g], config.template_views, config.seed, config.faults) for g in need]
            results = (
                list(map(_compute_setup, args)) if pool is None else pool.map(_compute_setup, args)
            )
            setups = dict(zip(need, results))
            groups_path = out / ".setups.pkl"
            with open(groups_path, "wb") as fh:
                pickle.dump(
                    {
                        g: dict(
                            setup=setups[g],
                            faults=config.faults,
                            closed_loop=config.closed_loop,
                            poses=poses_of[g],
                            setup_seed=config.seed,
                        )
                        for g in need
                    },
                    fh,
                )
            old = json.loads(setups_path.read_text()) if setups_path.exists() else {}
            old.update({g: _setup_json(s) for g, s in setups.items()})
            setups_path.write_text(json.dumps(old, indent=2) + "\n")
            for p in paths.values():
                p.parent.mkdir(parents=True, exist_ok=True)
            files = {g: open(paths[g], "a", encoding="utf-8") for g in need}
            work = [(str(groups_path), g, i, sd) for g, i, sd in tasks]
            stream = (
                map(_run_task, work)
                if pool is None
                else pool.imap_unordered(_run_task, work, chunksize=1)
            )
            bar = tqdm(
                total=len(tasks), desc="trials", unit="trial", disable=not progress, smoothing=0.1
            )
            try:
                for g, rec in stream:
                    files[g].write(json.dumps(rec) + "\n")
                    files[g].flush()
                    done[g].append(rec)
                    bar.update(1)
            finally:
                bar.close()
                for fh in files.values():
                    fh.close()
        finally:
            if pool is not None:
                pool.terminate()
                pool.join()
            _close_rigs()
    wall = time.perf_counter() - t0
    summary = summarise(
        config,
        {g: sorted(r, key=lambda r: r["trial"]) for g, r in done.items()},
        json.loads(setups_path.read_text()) if setups_path.exists() else {},
        wall,
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    from labkit.experiment.report import write_report

    write_report(out, summary)
    return summary


def _setup_json(s) -> dict:
    return dict(
        calibration_poses=s.calibration_poses,
        markers_seen=s.markers_seen,
        reprojection_rms_px=s.reprojection_rms_px,
        calibration_sim_s=s.calibration_sim_s,
        training_sim_s=s.training_sim_s,
        T_BC_error_mm=s.T_BC_error_mm,
        T_BC_error_deg=s.T_BC_error_deg,
        T_BC=np.asarray(s.T_BC).tolist(),
    )


def _stats(recs: list[dict]) -> dict:
    n = len(recs)
    k = sum(1 for r in recs if r["success"])
    ok = [r for r in recs if r["success"]]
    fails: dict[str, int] = {}
    for r in recs:
        if not r["success"]:
            fails[r["failure"]] = fails.get(r["failure"], 0) + 1

    def mean(key):
        v = [r[key] for r in ok if r[key] is not None]
        return float(np.mean(v)) if v else None

    return dict(
        trials=n,
        completed=k,
        success_rate=k / n if n else None,
        wilson_95=list(wilson_interval(k, n)) if n else None,
        mean_move_to_target_s=mean("move_to_target_s"),
        mean_target_to_station_s=mean("target_to_station_s"),
        failures=dict(sorted(fails.items())),
    )


def summarise(config: ExperimentConfig, done: dict, setups: dict, wall_s: float) -> dict:
    """Summary of the main run, Table 1's rows and the failed trials, from sorted records."""
    main = done["main"]
    s = _stats(main)
    s["wall_s"] = round(wall_s, 3)
    s["sim_s"] = float(sum(r["sim_time_s"] for r in main))
    s["config"] = config.to_json()
    s["setup"] = {k: v for k, v in setups.get("main", {}).items() if k != "T_BC"}
    s["failed_trials"] = [
        dict(trial=r["trial"], seed=r["seed"], failure=r["failure"], detail=r["detail"])
        for r in main
        if not r["success"]
    ]
    rows = []
    if config.table1_trials:
        for b in config.table1_budgets:
            g = "main" if b == config.calibration_poses else f"poses_{b:02d}"
            recs = [r for r in done.get(g, []) if r["trial"] < config.table1_trials]
            st = _stats(recs)
            su = setups.get(g, {})
            rows.append(
                dict(
                    calibration_poses=b,
                    calibration_sim_s=su.get("calibration_sim_s"),
                    T_BC_error_mm=su.get("T_BC_error_mm"),
                    T_BC_error_deg=su.get("T_BC_error_deg"),
                    **st,
                )
            )
    s["table1"] = rows
    s["paper"] = PAPER
    return s


def with_faults(config: ExperimentConfig, **faults) -> ExperimentConfig:
    """A copy of ``config`` with fault fields set (for sweeps)."""
    return replace(config, faults={**config.faults, **faults})
