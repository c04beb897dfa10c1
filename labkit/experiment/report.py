"""The experiment's report: the paper's Tables 1 and 2 beside the kit's, failures, and plots.

The report is given the summary and the records it is made from (it reads nothing from disk)
and writes ``report.md`` and its plots; ``summary.json`` is the runner's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from labkit.experiment.config import fault_label
from labkit.experiment.stats import wilson_interval

__all__ = ["write_report", "plot_summary", "errors_line", "faults_text", "TABLE1_MAPPING"]

#: How the paper's "training time" maps onto the kit (written into every report).
TABLE1_MAPPING = (
    "The paper's Table 1 varies a *training time* (5, 13, 30 and 54 min) without saying what was "
    "trained. The kit's real counterpart is the set-up the rig does before picking: the "
    "eye-to-hand calibration, in which the arm shows the marker on its gripper to the camera. Its "
    "budget is the number of marker views; each row runs the same first trials of the experiment "
    "(the same scenes) with a rig calibrated from that many views, and reports the simulated time "
    "the calibration took, how far the calibrated camera pose is from the truth (scored after the "
    "fact), the success rate and the mean times of Table 1's two columns."
)


def _f(v, fmt="{:.3f}"):
    return "n/a" if v is None else fmt.format(v)


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f}%"


def faults_text(faults: dict) -> str:
    """``"camera pose error 4 deg, image noise (std) 10 grey levels"``, or ``"none"``."""
    return ", ".join(fault_label(k, v) for k, v in faults.items()) or "none"


def errors_line(summary: dict, where: str = "trials.jsonl") -> str | None:
    """The line that says how many trials raised (kit bugs), or None if none did."""
    n = summary.get("errors", 0)
    if not n:
        return None
    s = "" if n == 1 else "s"
    return f"{n} trial{s} raised errors (kit bugs, not counted as picks): see {where}"


def plot_summary(summary: dict, out: Path, records: list[dict]) -> list[str]:
    """Write the PNG plots; returns their file names."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = []
    # success with its interval, beside the paper's
    fig, ax = plt.subplots(figsize=(4.6, 3.4))
    p = summary["paper"]["table2"]
    plo, phi = wilson_interval(p["completed"], p["trials"])
    bars = [(f"paper\n{p['completed']}/{p['trials']}", p["success_rate"], plo, phi, "0.6")]
    if summary["success_rate"] is not None:  # None: no trial ran to a result
        lo, hi = summary["wilson_95"]
        name = f"labkit\n{summary['completed']}/{summary['trials']}"
        bars.append((name, summary["success_rate"], lo, hi, "C0"))
    x = np.arange(len(bars))
    rate = np.array([b[1] for b in bars])
    lo, hi = np.array([b[2] for b in bars]), np.array([b[3] for b in bars])
    ax.bar(
        x,
        100 * rate,
        yerr=100 * np.stack([rate - lo, hi - rate]),
        capsize=6,
        color=[b[4] for b in bars],
    )
    ax.set_xticks(x, [b[0] for b in bars])
    ax.set_ylabel("picks completed (%)")
    ax.set_ylim(min(80, 100 * lo.min() - 2), 100.5)
    ax.set_title("Table 2: success with Wilson 95% intervals", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=120)
    plt.close(fig)
    names.append("success.png")
    # time histograms
    fig, axes = plt.subplots(1, 2, figsize=(7.5, 3.0))
    for ax, key, paper_key, title in (
        (axes[0], "move_to_target_s", "move_to_target_s", "move to target"),
        (axes[1], "target_to_station_s", "target_to_station_s", "target to station"),
    ):
        v = [r[key] for r in records if r["success"] and r[key] is not None]
        if v:
            ax.hist(v, bins=20, color="C0")
            ax.axvline(np.mean(v), color="k", lw=1, label=f"labkit mean {np.mean(v):.2f} s")
        pm = np.mean([row[paper_key] for row in summary["paper"]["table1"]])
        ax.axvline(pm, color="0.5", ls="--", lw=1, label=f"paper mean {pm:.2f} s")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("simulated seconds")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "times.png", dpi=120)
    plt.close(fig)
    names.append("times.png")
    # failure breakdown
    fig, ax = plt.subplots(figsize=(4.6, 3.0))
    fails = summary["failures"]
    if fails:
        ax.barh(list(fails), list(fails.values()), color="C3")
        ax.set_xlabel("trials")
    else:
        ax.text(0.5, 0.5, "no failures", ha="center", va="center", transform=ax.transAxes)
        ax.set_yticks([])
    ax.set_title(f"failures in {summary['trials']} picks", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "failures.png", dpi=120)
    plt.close(fig)
    names.append("failures.png")
    return names


def write_report(out, summary: dict, records: list[dict]) -> Path:
    """Write ``report.md`` (and the plots) into ``out``.

    Parameters
    ----------
    out : path
        The results directory.
    summary : dict
        What :func:`labkit.experiment.stats.summarise` made of ``records``.
    records : list of dict
        The main run's records, each trial once, sorted by trial.
    """
    out = Path(out)
    plots = plot_summary(summary, out, records)
    p2 = summary["paper"]["table2"]
    plo, phi = wilson_interval(p2["completed"], p2["trials"])
    ci = summary["wilson_95"]
    ci = "n/a" if ci is None else f"{100 * ci[0]:.1f}% - {100 * ci[1]:.1f}%"
    cfg = summary["config"]
    loop = (
        "closed loop (image servo before the grasp)"
        if cfg["closed_loop"]
        else "look-then-move (open loop, as the paper)"
    )
    lines = [
        "# labkit picking experiment",
        "",
        f"Bench scenario (section 4.1), {cfg['trials']} trials, seed {cfg['seed']}, {loop}"
        + (f", faults: {faults_text(cfg['faults'])}" if cfg["faults"] else "")
        + ". Every number below comes from the simulation (`trials.jsonl`); the paper's are "
        "quoted beside them.",
        "",
        "## Table 2: the result of the picking tasks",
        "",
        "| | trials | completed | success rate | Wilson 95% interval |",
        "|---|---:|---:|---:|---|",
        f"| paper (Du & Xu 2020) | {p2['trials']} | {p2['completed']} | "
        f"{100 * p2['success_rate']:.1f}% | {100 * plo:.1f}% - {100 * phi:.1f}% |",
        f"| labkit | {summary['trials']} | {summary['completed']} | "
        f"{_pct(summary['success_rate'])} | {ci} |",
        "",
    ]
    err = errors_line(summary)
    if err:
        which = ", ".join(str(e["trial"]) for e in summary["error_trials"])
        lines += [
            f"{err} (trials {which}). They are left out of the trials and the success rate "
            "above (not counted as failed picks); each record holds its traceback, and running "
            "the same command again runs them once more.",
            "",
        ]
    if summary["table1"]:
        lines += [
            "## Table 1: time spent against training",
            "",
            TABLE1_MAPPING,
            "",
            "| paper: training (min) | move to target (s) | target to station (s) | "
            "labkit: marker views | calibration (sim s) | T_BC error (mm / deg) | success | "
            "move to target (s) | target to station (s) |",
            "|---:|---:|---:|---:|---:|---|---:|---:|---:|",
        ]
        for prow, row in zip(summary["paper"]["table1"], summary["table1"]):
            raised = f" (+{row['errors']} raised)" if row.get("errors") else ""
            lines.append(
                f"| {prow['training_min']} | {prow['move_to_target_s']:.3f} | "
                f"{prow['target_to_station_s']:.3f} | "
                f"{row['calibration_poses']} | {_f(row['calibration_sim_s'], '{:.1f}')} | "
                f"{_f(row['T_BC_error_mm'], '{:.1f}')} / {_f(row['T_BC_error_deg'], '{:.2f}')} | "
                f"{row['completed']}/{row['trials']}{raised} | "
                f"{_f(row['mean_move_to_target_s'])} | {_f(row['mean_target_to_station_s'])} |"
            )
        lines += [""]
    lines += [
        "## Timings (simulated seconds, successful trials)",
        "",
        f"Mean move to target {_f(summary['mean_move_to_target_s'])} s; mean target to station "
        f"{_f(summary['mean_target_to_station_s'])} s. Move to target runs from the start of "
        "motion until the pepper is held; target to station from the lift until the release "
        "over the bin.",
        "",
        "## Failures",
        "",
    ]
    if summary["failed_trials"]:
        lines += ["| trial | seed | failure | detail |", "|---:|---:|---|---|"]
        for f in summary["failed_trials"]:
            lines.append(f"| {f['trial']} | {f['seed']} | {f['failure']} | {f['detail'] or ''} |")
        lines += [
            "",
            "Replay one with `labkit pick --seed SEED --record trial.npz` and "
            "`labkit view --replay trial.npz`.",
        ]
    else:
        lines.append("None.")
    if summary.get("error_trials"):
        lines += [
            "",
            "## Trials that raised (kit bugs, not counted as picks)",
            "",
            "| trial | seed | error |",
            "|---:|---:|---|",
        ]
        for e in summary["error_trials"]:
            detail = e["detail"].replace("|", "\\|").replace("\n", " ")
            lines.append(f"| {e['trial']} | {e['seed']} | {detail} |")
        lines += ["", "The traceback of each is in its record in `trials.jsonl`."]
    lines += [
        "",
        "## Open against closed loop",
        "",
        "The paper claims robustness to calibration error for its image-based control. Measure "
        "it with `labkit sweep --fault calib-deg --levels 0 2 4 6 8 --loop both`, which runs one "
        "experiment per level and loop and writes `report.md` and `sweep.png` with both curves "
        "(the README quotes a run).",
    ]
    lines += ["", "## Plots", ""] + [f"![{n}]({n})" for n in plots]
    s = summary.get("setup") or {}
    if s:
        lines += [
            "",
            "## Set-up of the main rig",
            "",
            f"Calibrated from {s['markers_seen']} of {s['calibration_poses']} marker views in "
            f"{s['calibration_sim_s']:.1f} simulated s; reprojection "
            f"{s['reprojection_rms_px']:.2f} px rms; camera pose off the truth by "
            f"{s['T_BC_error_mm']:.1f} mm and {s['T_BC_error_deg']:.2f} deg.",
        ]
    lines += [
        "",
        f"Wall time of the last run: {summary['wall_s']:.1f} s for {summary['sim_s']:.0f} "
        "simulated s.",
        "",
    ]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
