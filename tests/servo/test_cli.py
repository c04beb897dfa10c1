"""``labkit servo``."""

import json

import pytest

from labkit.cli import main


def test_servo_json_has_the_issue_keys(capsys):
    assert main(["servo", "--law", "switching", "--starts", "5", "--seed", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("law", "converged_fraction", "median_iterations", "final_error_px_max", "reasons"):
        assert key in data
    assert data["law"] == "switching" and data["converged_fraction"] == 1.0
    assert data["final_error_px_max"] < 0.5


@pytest.mark.slow
def test_servo_error_options_reach_the_run(capsys):
    main(["servo", "--law", "ibvs", "--starts", "3", "--json"])
    a = json.loads(capsys.readouterr().out)
    main(
        [
            "servo",
            "--law",
            "ibvs",
            "--starts",
            "3",
            "--json",
            "--focal-error",
            "0.2",
            "--depth-error",
            "2",
            "--pixel-noise",
            "0.1",
        ]
    )
    b = json.loads(capsys.readouterr().out)
    assert (
        b["errors"]["focal"] == 0.2
        and b["errors"]["depth"] == 2.0
        and b["errors"]["pixel_noise"] == 0.1
    )
    assert (
        a["median_iterations"] != b["median_iterations"]
        or a["final_error_px_max"] != b["final_error_px_max"]
    )


@pytest.mark.slow
def test_servo_text_and_plot(tmp_path, capsys):
    path = tmp_path / "servo.png"
    assert main(["servo", "--law", "direct", "--starts", "2", "--plot", str(path)]) == 0
    out = capsys.readouterr().out
    assert "converged" in out and path.stat().st_size > 10_000


def test_servo_bad_input_is_a_clear_error(capsys):
    assert main(["servo", "--starts", "0"]) == 2
    assert "argument --starts: expected a number of starts >= 1, got 0" in capsys.readouterr().err


def test_servo_option_choices_are_the_library_constants():
    import argparse

    from labkit.cli import build_parser
    from labkit.servo.laws import DEPTH_MODES
    from labkit.servo.robot import CONFIGURATIONS
    from labkit.servo.sim import LAWS

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    choices = {a.dest: tuple(a.choices) for a in sub.choices["servo"]._actions if a.choices}
    assert choices == {"law": LAWS, "configuration": CONFIGURATIONS, "depth": DEPTH_MODES}
