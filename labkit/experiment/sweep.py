"""Sweeps: success against the level of one fault, open loop against closed loop."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from labkit.errors import ConfigurationError
from labkit.experiment.runner import ExperimentConfig, run_experiment, with_faults
from labkit.sim.bench.faults import FAULTS as BENCH_FAULTS

__all__ = ["FAULTS", "run_sweep", "plot_sweep"]

#: Sweepable faults: CLI name -> (Faults field, axis label), from the bench's registry.
FAULTS = {s.flag.removeprefix("--"): (s.name, s.label) for s in BENCH_FAULTS}


def run_sweep(
    fault: str,
    levels,
    out,
    trials: int = 40,
    seed: int = 0,
    loops=("open",),
    workers=None,
    progress: bool = True,
) -> dict:
    """Run one experiment per (loop, level) into ``out/<loop>_<level>/`` (each resumable) and
    write ``sweep.json`` and ``sweep.png``."""
    if fault not in FAULTS:
        raise ConfigurationError(f"unknown fault {fault!r}; choose one of {', '.join(FAULTS)}")
    field, label = FAULTS[fault]
    out = Path(out)
    base = ExperimentConfig(trials=trials, seed=seed, table1_trials=0)
    rows = []
    for loop in loops:
        if loop not in ("open", "closed"):
            raise ConfigurationError(f"loop must be 'open' or 'closed', got {loop!r}")
        for level in levels:
            value = int(level) if field == "n_distractors" else float(level)
            cfg = replace(with_faults(base, **{field: value}), closed_loop=(loop == "closed"))
            s = run_experiment(cfg, out / f"{loop}_{level}", workers=workers, progress=progress)
            rows.append(
                dict(
                    loop=loop,
                    level=value,
                    trials=s["trials"],
                    completed=s["completed"],
                    success_rate=s["success_rate"],
                    wilson_95=s["wilson_95"],
                    failures=s["failures"],
                )
            )
    result = dict(fault=fault, field=field, label=label, rows=rows)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    plot_sweep(result, out / "sweep.png")
    write_sweep_report(result, out / "report.md", trials=trials, seed=seed)
    return result


def write_sweep_report(result: dict, path, trials: int, seed: int) -> None:
    """``report.md`` of a sweep: success against the fault's level, open and closed loop side by side."""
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
        f"{trials} bench trials per point, seed {seed}; each point is an experiment of its own in this directory "
        f"(`<loop>_<level>/report.md`). Success with its Wilson 95% interval:",
        "",
        "| | " + " | ".join(f"{lv:g}" for lv in levels) + " |",
        "|---|" + "---:|" * len(levels),
    ]
    for lp in loops:
        row = []
        for lv in levels:
            r = cell.get((lp, lv))
            row.append(
                ""
                if r is None
                else f"{r['completed']}/{r['trials']} ({100 * r['wilson_95'][0]:.0f}-{100 * r['wilson_95'][1]:.0f}%)"
            )
        lines.append(f"| {name[lp]} | " + " | ".join(row) + " |")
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
        rows = [r for r in result["rows"] if r["loop"] == loop]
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
