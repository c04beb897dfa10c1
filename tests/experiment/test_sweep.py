"""The sweep's report and plot, from rows of known values."""

from labkit.experiment.config import fault_spec
from labkit.experiment.sweep import plot_sweep, run_sweep, write_sweep_report


def test_sweep_report_shows_both_loops(tmp_path):
    rows = [
        dict(
            loop="open",
            level=0.0,
            trials=10,
            completed=10,
            success_rate=1.0,
            wilson_95=[0.72, 1.0],
            failures={},
        ),
        dict(
            loop="open",
            level=4.0,
            trials=10,
            completed=1,
            success_rate=0.1,
            wilson_95=[0.02, 0.4],
            failures={"grasp_missed": 9},
        ),
        dict(
            loop="closed",
            level=0.0,
            trials=10,
            completed=10,
            success_rate=1.0,
            wilson_95=[0.72, 1.0],
            failures={},
        ),
        dict(
            loop="closed",
            level=4.0,
            trials=10,
            completed=9,
            success_rate=0.9,
            wilson_95=[0.6, 0.98],
            failures={"collision": 1},
        ),
    ]
    rows[3]["errors"] = 2
    result = dict(
        fault="calib-deg", field="calib_deg", label=fault_spec("calib-deg").label, rows=rows
    )
    write_sweep_report(result, tmp_path / "report.md", trials=10, seed=0)
    plot_sweep(result, tmp_path / "sweep.png")
    text = (tmp_path / "report.md").read_text()
    assert "| look-then-move" in text and "| closed loop" in text
    assert "1/10 (2-40%)" in text and "9/10 (60-98%, 2 raised)" in text
    assert "not counted as picks" in text
    assert (tmp_path / "sweep.png").stat().st_size > 5000


def test_a_bad_level_is_refused_before_any_point_runs(tmp_path, monkeypatch):
    ran = []
    monkeypatch.setattr("labkit.experiment.sweep.run_experiment", lambda *a, **k: ran.append(a))
    import pytest

    from labkit.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match=r"\(--calib-deg\) must be a finite number"):
        run_sweep("calib-deg", [0.0, 2.0, float("nan")], tmp_path, loops=("open", "closed"))
    with pytest.raises(ConfigurationError, match="unknown fault"):
        run_sweep("tilt", [1.0], tmp_path)
    assert ran == [] and list(tmp_path.iterdir()) == []
