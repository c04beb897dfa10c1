"""The sweep's report and plot, from rows of known values."""

from labkit.experiment.sweep import FAULTS, plot_sweep, write_sweep_report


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
    result = dict(fault="calib-deg", field="calib_deg", label=FAULTS["calib-deg"][1], rows=rows)
    write_sweep_report(result, tmp_path / "report.md", trials=10, seed=0)
    plot_sweep(result, tmp_path / "sweep.png")
    text = (tmp_path / "report.md").read_text()
    assert "| look-then-move" in text and "| closed loop" in text
    assert "1/10 (2-40%)" in text and "9/10 (60-98%)" in text
    assert (tmp_path / "sweep.png").stat().st_size > 5000
