"""The ``labkit`` command line."""

import json
import re
import subprocess
import sys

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
