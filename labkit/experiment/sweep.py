"""Sweeps: success against the level of one fault, open loop against closed loop."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from labkit.errors import ConfigurationError
from labkit.experiment.config import ExperimentConfig, fault_spec, flag_name, is_count, with_faults
from labkit.experiment.runner import _executor, _where, run_experiment

__all__ = ["run_sweep", "plot_sweep", "write_sweep_report"]


def run_sweep(
    fault: str,
    levels=None,
    out=None,
    trials: int = 40,
    seed: int = 0,
    loops=("open",),
    workers=None,
    progress: bool = True,
    where=None,
) -> dict:
    """Run one experiment per (loop, level) into ``out/<loop>_<level>/`` (each resumable) and
    write ``sweep.json``, ``sweep.png`` and ``report.md``.

    Parameters
    ----------
    fault : str
        The fault's flag (``calib-deg``) or field name (``calib_deg``), from the rig's registry
        (:func:`labkit.experiment.config.fault_specs`).
    levels : sequence of float, optional
        Its levels (default: the registry's).
    out : path
        The sweep's directory (default ``runs/sweep_<flag>``).
    workers, where
        Where the trials run (:func:`~labkit.experiment.runner.run_experiment`); every point
        runs on the same workers (one pool or one Dask cluster for the whole sweep).
    """
    spec = fault_spec(fault)
    levels = list(spec.levels if levels is None else levels)
    if not levels:
        raise ConfigurationError(f"give at least one level of {flag_name(spec)}")
    out = Path(out if out is not None else f"runs/sweep_{flag_name(spec)}")
    for loop in loops:
        if loop not in ("open", "closed"):
            raise ConfigurationError(f"loop must be 'open' or 'closed', got {loop!r}")
    base = ExperimentConfig(trials=trials, seed=seed, table1_trials=0)
    # every point checked before the first one runs (a bad level costs no experiment)
    points = [
        (
            loop,
            level,
            replace(with_faults(base, **{spec.name: level}), closed_loop=loop == "closed"),
        )
        for loop in loops
        for level in levels
    ]
    rows = []
    with _executor(_where(workers, where), sum(c.trials for _, _, c in points)) as ex:
        for loop, level, cfg in points:
            s = run_experiment(cfg, out / f"{loop}_{float(level)}", progress=progress, where=ex)
            rows.append(_row(spec, loop, level, s))
    result = dict(fault=flag_name(spec), field=spec.name, label=spec.label, rows=rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    plot_sweep(result, out / "sweep.png")
    write_sweep_report(result, out / "report.md", trials=trials, seed=seed)
    return result


def _row(spec, loop: str, level, s: dict) -> dict:
    """A point's row of ``sweep.json``, from its experiment's summary."""
    value = int(level) if is_count(spec) else float(level)
    return dict(
        loop=loop,
        level=value,
        trials=s["trials"],
        completed=s["completed"],
        success_rate=s["success_rate"],
        wilson_95=s["wilson_95"],
        failures=s["failures"],
        errors=s["errors"],
    )


def write_sweep_report(result: dict, path, trials: int, seed: int) -> None:
    """``report.md`` of a sweep: success against the fault's level, open and closed loop side by
    side."""
    levels = sorted({r["level"] for r in result["rows"]})
    loops = [lp for lp in ("open", "closed") if any(r["loop"] == lp for r in result["rows"])]
    name = {
        "open": "look-then-move (open loop, the paper's section 4.1)",
        "closed": "closed loop (image point servo before the grasp)",
    }
    cell = {(r["loop"], r["level"]): r for r in result["rows"]}
    lines = [
        f"# labkit sweep: {result['label']}",
        "",
        f"{trials} bench trials per point, seed {seed}; each point is an experiment of its own in "
        "this directory (`<loop>_<level>/report.md`). Success with its Wilson 95% interval:",
        "",
        "| | " + " | ".join(f"{lv:g}" for lv in levels) + " |",
        "|---|" + "---:|" * len(levels),
    ]
    for lp in loops:
        row = []
        for lv in levels:
            r = cell.get((lp, lv))
            if r is None:
                row.append("")
                continue
            ci = (
                "n/a"
                if r["wilson_95"] is None
                else (f"{100 * r['wilson_95'][0]:.0f}-{100 * r['wilson_95'][1]:.0f}%")
            )
            raised = f", {r['errors']} raised" if r.get("errors") else ""
            row.append(f"{r['completed']}/{r['trials']} ({ci}{raised})")
        lines.append(f"| {name[lp]} | " + " | ".join(row) + " |")
    if any(r.get("errors") for r in result["rows"]):
        lines += [
            "",
            "Trials that raised (kit bugs) are not counted as picks: see each point's "
            "`trials.jsonl` for their tracebacks.",
        ]
    lines += ["", "![sweep](sweep.png)", "", "Failures by level:", ""]
    for r in result["rows"]:
        lines.append(f"- {r['loop']} at {r['level']:g}: {r['failures'] or 'none'}")
    Path(path).write_text("\n".join(lines) + "\n")


def plot_sweep(result: dict, path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    for loop, colour in (("open", "C3"), ("closed", "C0")):
        rows = [r for r in result["rows"] if r["loop"] == loop and r["success_rate"] is not None]
        if not rows:
            continue
        x = np.array([r["level"] for r in rows], dtype=float)
        y = np.array([100 * r["success_rate"] for r in rows])
        lo = y - np.array([100 * r["wilson_95"][0] for r in rows])
        hi = np.array([100 * r["wilson_95"][1] for r in rows]) - y
        ax.errorbar(
            x,
            y,
            yerr=[lo, hi],
            marker="o",
            capsize=4,
            color=colour,
            label="look-then-move (open loop)" if loop == "open" else "image servo (closed loop)",
        )
    ax.axhline(94.5, color="0.5", ls="--", lw=1, label="paper: 94.5%")
    ax.set_xlabel(result["label"])
    ax.set_ylabel("picks completed (%)")
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
