"""Options are checked before anything is written; the fault options come from the registry."""

import argparse

import pytest

from labkit.cli import build_parser, main
from labkit.errors import ConfigurationError
from labkit.experiment.config import ExperimentConfig, fault_spec, fault_specs


@pytest.mark.parametrize(
    "kw, match",
    [
        (
            dict(faults={"pixel_noise": float("nan")}),
            r"pixel_noise \(--pixel-noise\) must be a finite number",
        ),
        (
            dict(faults={"calib_deg": float("inf")}),
            r"calib_deg \(--calib-deg\) must be a finite number",
        ),
        (dict(faults={"calib_mm": "3"}), r"calib_mm \(--calib-mm\) must be a number"),
        (dict(faults={"calib_mm": True}), r"calib_mm \(--calib-mm\) must be a number"),
        (dict(faults={"n_distractors": 2.5}), r"n_distractors \(--clutter\) is a count"),
        (dict(faults={"calib_deg": -1.0}), "calib_deg must be >= 0"),
        (dict(faults={"no_such": 1.0}), "unknown fault"),
        (dict(trials=0), "trials must be >= 1"),
        (dict(trials=2.5), "trials must be a whole number"),
        (dict(trials=float("nan")), "trials must be a whole number"),
        (dict(trials=True), "trials must be a whole number"),
        (dict(trials=10, table1_trials=11), r"table1_trials must be in 0..10"),
        (dict(calibration_poses=5), "calibration_poses must be >= 6"),
        (dict(template_views=0), "template_views must be >= 1"),
        (dict(table1_budgets=(6, 4)), "budget"),
        (dict(table1_budgets=()), "at least one budget"),
        (dict(closed_loop="yes"), "closed_loop must be True or False"),
        (dict(seed=-1), "non-negative integer"),
    ],
)
def test_bad_options_are_refused(kw, match):
    with pytest.raises(ConfigurationError, match=match):
        ExperimentConfig(**kw)


def test_a_configuration_is_stored_canonically():
    """The same experiment, however it is spelt, finds the same results directory acceptable."""
    a = ExperimentConfig(trials=10.0, table1_trials=0, faults={"calib_deg": 4, "pixel_noise": 0.0})
    b = ExperimentConfig(
        trials=10, table1_trials=0, faults={"calib_deg": 4.0, "n_distractors": None}
    )
    assert a.to_json() == b.to_json() and a.faults == {"calib_deg": 4.0}
    assert type(a.trials) is int and type(a.faults["calib_deg"]) is float
    c = ExperimentConfig(faults={"n_distractors": 2.0})
    assert c.faults == {"n_distractors": 2} and type(c.faults["n_distractors"]) is int


@pytest.mark.parametrize(
    "options",
    [
        ["--pixel-noise", "nan"],
        ["--calib-deg", "inf"],
        ["--focal-error", "0.9"],
        ["--trials", "0"],
        ["--calibration-poses", "3"],
    ],
)
def test_bad_options_write_nothing(tmp_path, capsys, options):
    out = tmp_path / "run"
    assert main(["experiment", "--no-progress", "--out", str(out), *options]) == 2
    assert "labkit experiment: error:" in capsys.readouterr().err
    assert not out.exists()


def _sub(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def test_fault_options_come_from_the_registry():
    specs = fault_specs()
    assert len(specs) >= 7 and len({s.flag for s in specs}) == len(specs)
    for name in ("experiment",):
        opts = {a.dest: a for a in _sub(name)._actions}
        for spec in specs:
            action = opts[spec.name]
            assert action.option_strings == [spec.flag]
            assert action.help.startswith(spec.help) and action.default is None
    fault = next(a for a in _sub("sweep")._actions if a.dest == "fault")
    assert list(fault.choices) == [s.flag.removeprefix("--") for s in specs]


def test_fault_lookup_by_flag_or_field():
    assert fault_spec("calib-deg") is fault_spec("calib_deg")
    with pytest.raises(ConfigurationError, match="unknown fault 'tilt'; the faults are"):
        fault_spec("tilt")


def test_fault_options_reach_the_configuration(monkeypatch, tmp_path):
    seen = {}

    def fake_run(cfg, out, **kw):
        seen["cfg"] = cfg
        raise KeyboardInterrupt

    monkeypatch.setattr("labkit.experiment.runner.run_experiment", fake_run)
    argv = ["experiment", "--out", str(tmp_path), "--calib-deg", "4", "--clutter", "2"]
    assert main(argv + ["--pixel-noise", "0"]) == 130
    assert seen["cfg"].faults == {"calib_deg": 4.0, "n_distractors": 2}
