"""The ``labkit`` command line."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from labkit.cli import COMMAND_MODULES, build_parser, main


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "labkit.cli", *args], capture_output=True, text=True, timeout=300
    )


def sub_commands(parser=None) -> dict:
    """The sub-command parsers, by name, as ``labkit.cli.build_parser`` registers them."""
    import argparse

    parser = build_parser() if parser is None else parser
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


SUB_COMMANDS = sorted(sub_commands())


def test_help_lists_every_sub_command():
    out = run("--help")
    assert out.returncode == 0, out.stderr
    assert len(SUB_COMMANDS) >= len(COMMAND_MODULES) and {
        "arm",
        "fk",
        "ik",
        "urdf",
        "view",
        "exercises",
    } <= set(SUB_COMMANDS)
    for cmd in SUB_COMMANDS:
        assert re.search(rf"^    {re.escape(cmd)}( |$)", out.stdout, re.M), (
            f"labkit --help does not list {cmd}"
        )


@pytest.mark.parametrize("cmd", SUB_COMMANDS)
def test_every_sub_command_has_a_working_help(cmd, capsys):
    with pytest.raises(SystemExit) as info:
        main([cmd, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: labkit {cmd}") and "-h, --help" in out


def test_console_script_is_installed():
    import shutil

    exe = shutil.which("labkit")
    assert exe, "the console script `labkit` is not on PATH: pip install -e ."
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "COMMAND" in out.stdout


def test_arm_json(capsys):
    assert main(["arm", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["d"] == [0.05, 0.27, 0.07, 0.3, 0.12]
    assert len(data["dh"]) == 7


def test_ik_json_lists_8_branches_and_the_input_among_them(capsys):
    q = [0.3, 0.6, 1.9, 0.4, -0.7, 1.1]
    assert main(["ik", *map(str, q), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 8
    assert any(r["valid"] and max(abs(a - b) for a, b in zip(r["q"], q)) < 1e-9 for r in rows)


def test_fk_prints_the_pose(capsys):
    assert main(["fk", "0", "0", "0", "0", "0", "0"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("T_06 =") and "0.39" in out  # d1 + d2 + d3 = 0.39 m


def test_bad_input_is_a_clear_error_not_a_traceback():
    out = run("fk", "0", "0", "nan", "0", "0", "0")
    assert out.returncode == 2
    assert (
        "labkit fk: error:" in out.stderr and "NaN" in out.stderr and "Traceback" not in out.stderr
    )


@pytest.mark.parametrize("name", COMMAND_MODULES)
def test_command_modules_register(name):
    import argparse
    import importlib

    parser = argparse.ArgumentParser(prog="labkit")
    importlib.import_module(name).register(parser.add_subparsers(dest="command"))
    assert sub_commands(parser), f"{name}.register added no sub-command"


# -- lazy sub-commands ---------------------------------------------------------------------------
def test_the_command_table_is_what_the_modules_register():
    """labkit --help lists COMMANDS without importing a module: they must agree, in order."""
    import argparse

    from labkit.cli import COMMANDS, load_command_module

    for module in COMMAND_MODULES:
        parser = argparse.ArgumentParser(prog="labkit")
        sub = parser.add_subparsers(dest="command")
        load_command_module(module).register(sub)
        registered = [(a.dest, a.help) for a in sub._choices_actions]
        listed = [(n, h) for n, (m, h) in COMMANDS.items() if m == module]
        assert registered == listed, f"labkit.cli.COMMANDS is out of step with {module}.register"


HEAVY = ("numpy", "numba", "sympy", "pybullet", "nbformat", "meshcat", "matplotlib", "cv2")
#: Usage errors (and help) that must answer without the scientific stack.
CHEAP_INVOCATIONS = [
    ["--help"],
    ["nosuchcommand"],
    ["fk", "0", "0"],
    ["fk", "0", "0", "nan", "0", "0", "0"],
    ["fk", "--help"],
    ["ik", "0", "inf", "0", "0", "0", "0"],
    ["arm", "--json=1"],
    ["urdf", "--out", "/proc/version/x.urdf"],
    ["paper-check", "--markdown", "/proc/version/e.md"],
    ["servo", "--seed", "-1"],
    ["servo", "--starts", "2.7"],
    ["view", "--timeout", "nan"],
    ["view", "--replay", "/no/such/recording.npz"],
    ["exercises", "--dest", "/proc/version"],
    ["grade", "/no/such.ipynb", "--timeout", "inf"],
    ["pick", "--seed", "x"],
]


def test_help_and_usage_errors_load_nothing_heavy():
    """A timing-free stand-in for "answers in well under a second": no heavy module is imported."""
    code = (
        "import sys\n"
        "from labkit.cli import main\n"
        f"for argv in {CHEAP_INVOCATIONS!r}:\n"
        "    try:\n"
        "        main(argv)\n"
        "    except SystemExit:\n"
        "        pass\n"
        f"    heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
        "    assert not heavy, (argv, heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]


def test_python_dash_m_labkit_is_the_command_line():
    out = subprocess.run(
        [sys.executable, "-m", "labkit", "--version"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0 and out.stdout.strip().startswith("labkit ")


# -- numbers as positionals ----------------------------------------------------------------------
@pytest.mark.parametrize("value", ["-1e-3", "-.5", "-1E+2", "-5.", "-0", "-2.5e-1"])
def test_negative_numbers_in_any_spelling_are_values(value, capsys):
    q = ["0", value, "0", "0", "0", "0"]
    assert main(["fk", *q]) == 0
    assert main(["ik", *q, "--json"]) == 0
    capsys.readouterr()


def test_negative_joints_reach_view_q(tmp_path, capsys):
    out = tmp_path / "arm.html"
    q = ["0", "-1e-1", "1.6", "-.5", "0.9", "-1E-2"]
    assert main(["view", "--q", *q, "--export", str(out)]) == 0
    assert out.exists()
    assert "[0.000, -0.100, 1.600, -0.500, 0.900, -0.010]" in capsys.readouterr().out


@pytest.mark.parametrize("value", ["-inf", "inf", "-nan", "nan", "-infinity", "1e999"])
def test_non_finite_joints_are_refused_naming_the_argument(value, capsys):
    assert main(["fk", "0", value, "0", "0", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "argument Q: expected a finite number" in err
    assert "labkit fk --help" in err


# -- the error boundary --------------------------------------------------------------------------
def _raising(exc):
    def cmd(args):
        raise exc

    return cmd


@pytest.mark.parametrize(
    "exc,status,says",
    [
        (RuntimeError("boom"), 1, "labkit arm: internal error: RuntimeError: boom"),
        (PermissionError(13, "Permission denied", "/x/y"), 1, "Permission denied: /x/y"),
        (KeyboardInterrupt(), 130, "labkit arm: interrupted"),
        (ValueError("not ours"), 1, "internal error: ValueError: not ours"),
    ],
)
def test_every_failure_is_one_line_with_its_status(monkeypatch, capsys, exc, status, says):
    import labkit.kinematics.cli as kcli

    monkeypatch.setattr(kcli, "_cmd_arm", _raising(exc))
    assert main(["arm"]) == status
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err and "Traceback" not in err


def test_a_labkit_error_is_bad_input(monkeypatch, capsys):
    import labkit.kinematics.cli as kcli
    from labkit.errors import UnreachableError

    monkeypatch.setattr(kcli, "_cmd_arm", _raising(UnreachableError("0.12 m beyond reach")))
    assert main(["arm"]) == 2
    assert capsys.readouterr().err == "labkit arm: error: 0.12 m beyond reach\n"


def test_debug_shows_the_traceback(monkeypatch):
    import labkit.kinematics.cli as kcli

    monkeypatch.setattr(kcli, "_cmd_arm", _raising(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        main(["--debug", "arm"])


def test_a_usage_error_returns_2_in_process(capsys):
    assert main(["servo", "--seed", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("labkit servo: error: argument --seed: seed must be a non-negative")
    assert err.count("\n") == 1


# -- labkit._cli's types -------------------------------------------------------------------------
def test_counts_refuse_fractions_and_say_what_a_huge_one_would_cost():
    import argparse

    from labkit import _cli

    trials = _cli.count(1, _cli.MAX_TRIALS, what="trials", cost=_cli.trial_cost)
    assert trials("3") == 3 and trials(str(_cli.MAX_TRIALS)) == _cli.MAX_TRIALS
    for bad in ("2.7", "3.0", "1e3", "nan", "", "three"):
        with pytest.raises(argparse.ArgumentTypeError, match="whole number"):
            trials(bad)
    with pytest.raises(argparse.ArgumentTypeError, match=">= 1"):
        trials("0")
    with pytest.raises(argparse.ArgumentTypeError) as info:
        trials(str(10 * _cli.MAX_TRIALS))
    hours = 10 * _cli.MAX_TRIALS * _cli.TRIAL_WALL_S / 3600
    assert f"about {hours:.3g} h" in str(info.value)


def test_floats_refuse_what_is_out_of_range():
    import argparse

    from labkit import _cli

    assert _cli.probability("0") == 0.0 and _cli.positive_float("1e-9") == 1e-9
    for parse, bad in [
        (_cli.probability, "1"),
        (_cli.probability, "-0.1"),
        (_cli.positive_float, "0"),
        (_cli.nonnegative_float, "-1e-9"),
        (_cli.timeout, "0"),
        (_cli.timeout, "inf"),
        (_cli.finite_float, "nan"),
    ]:
        with pytest.raises(argparse.ArgumentTypeError):
            parse(bad)


def test_output_paths_are_checked_without_writing(tmp_path):
    from labkit import _cli

    afile = tmp_path / "afile"
    afile.write_text("x")
    before = sorted(tmp_path.rglob("*"))
    assert _cli.output_file_problem(str(tmp_path / "new" / "deeper" / "out.json")) is None
    assert _cli.output_file_problem(str(afile)) is None  # an existing, writable file
    assert "is a directory" in _cli.output_file_problem(str(tmp_path))
    assert "is a file, not a directory" in _cli.output_file_problem(str(afile / "x.json"))
    assert "not writable" in _cli.output_file_problem("/sys/labkit-test.json")
    assert "ending in .html" in _cli.output_file_problem(str(tmp_path / "a.png"), (".html",))
    assert _cli.output_dir_problem(str(tmp_path / "new")) is None
    assert "is a file" in _cli.output_dir_problem(str(afile))
    assert "is a file" in _cli.output_dir_problem(str(afile / "sub"))
    assert sorted(tmp_path.rglob("*")) == before, "a check wrote something"


def test_input_files_must_exist_and_hold_something(tmp_path):
    from labkit import _cli

    (tmp_path / "empty").write_bytes(b"")
    (tmp_path / "full").write_bytes(b"x")
    assert _cli.input_file_problem(str(tmp_path / "full")) is None
    assert _cli.input_file_problem(str(tmp_path / "none")).startswith("no such file")
    assert _cli.input_file_problem(str(tmp_path / "empty")).endswith("is empty")
    assert "is a directory" in _cli.input_file_problem(str(tmp_path))


# -- --json prints one JSON document -------------------------------------------------------------
#: Cheap arguments for every command with a ``--json`` flag (found by introspection below).
#: A small saved map (`labkit map --seed 0 --rows 1 --length 1`), for `labkit localise`.
MOBILE_MAP = Path(__file__).parent / "mobile" / "data" / "map_1x1"
JSON_ARGS = {
    "arm": [],
    "grade": [
        str(
            Path(__file__).resolve().parents[1]
            / "exercises"
            / "07_stereo_vision_and_depth_error.ipynb"
        )
    ],
    "ik": ["0.3", "0.6", "1.9", "0.4", "-0.7", "1.1"],
    "paper-check": [],
    "servo": ["--starts", "2"],
    "pick": [],
    "experiment": [
        "--trials",
        "2",
        "--table1-trials",
        "0",
        "--calibration-poses",
        "6",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        "{TMP}/experiment",
    ],  # fmt: skip
    "map": ["--rows", "1", "--length", "1", "--out", "{TMP}/map"],
    "localise": ["--map", str(MOBILE_MAP), "--particles", "50"],
    "row": ["--length", "1"],
}


def _json_flag_commands() -> list[str]:
    import argparse

    return sorted(
        name
        for name, sub in sub_commands().items()
        for a in sub._actions
        if "--json" in a.option_strings and isinstance(a, argparse._StoreTrueAction)
    )


def test_every_json_flag_has_cheap_arguments():
    assert set(_json_flag_commands()) == set(JSON_ARGS)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", sorted(JSON_ARGS))
def test_json_flag_prints_exactly_one_json_document(cmd, tmp_path):
    args = [a.format(TMP=tmp_path) for a in JSON_ARGS[cmd]]
    out = subprocess.run(
        [sys.executable, "-m", "labkit", cmd, *args, "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    json.loads(out.stdout)  # the whole of stdout, nothing before or after


# -- urdf ----------------------------------------------------------------------------------------
def test_urdf_writes_into_the_current_directory_not_the_package(tmp_path, monkeypatch, capsys):
    from pathlib import Path

    committed = Path(__file__).resolve().parents[1] / "assets" / "arm" / "seed_arm.urdf"
    before = committed.stat().st_mtime_ns
    monkeypatch.chdir(tmp_path)
    assert main(["urdf"]) == 0
    assert (tmp_path / "seed_arm.urdf").read_text() == committed.read_text()
    assert committed.stat().st_mtime_ns == before
    assert "wrote seed_arm.urdf" in capsys.readouterr().out
