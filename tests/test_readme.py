"""The README says what is true: CI runs its test command, its command table names real
sub-commands and flags, its links resolve, its Python constraint is pyproject's."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from labkit.cli import main as labkit_main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _shell_blocks() -> list[str]:
    return re.findall(r"```(?:bash|sh)\n(.*?)```", README, flags=re.S)


def _command_table() -> list[tuple[str, str]]:
    """``(sub-command, the README's text about it)`` for every ``labkit ...`` in the table under
    "## Command line" (a row may name several commands; its description belongs to the last)."""
    section = README.split("## Command line", 1)[1].split("\n## ", 1)[0]
    rows = [r for r in section.splitlines() if r.startswith("| `labkit")]
    out = []
    for row in rows:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", row)[1:-1]]
        uses = re.findall(r"`(labkit [^`]*)`", cells[0])
        for k, use in enumerate(uses):
            text = use + (" " + cells[1] if k == len(uses) - 1 else "")
            out.append((use.split()[1], text.replace("\\|", "|")))
    return out


def _help(command: str, capsys) -> str:
    try:
        code = labkit_main([*command.split(), "--help"])
    except SystemExit as exc:  # argparse exits after printing the help
        code = exc.code
    assert code in (0, None), f"labkit {command} --help exited with {code}"
    return capsys.readouterr().out


def test_ci_runs_the_readmes_test_command_verbatim():
    # the one block that installs the test extra and runs pytest (the quick-loop block only runs it)
    (test,) = [b for b in _shell_blocks() if "pytest" in b and '".[test]"' in b]
    readme_line = test.strip().splitlines()[-1].strip()
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    commands = [
        ln.strip() for ln in ci.splitlines() if ln.strip() and not ln.lstrip().startswith("#")
    ]
    assert commands[-1] == readme_line, ".ci/run's last command must be the README's test command"


def test_the_run_command_installs_the_kit_and_runs_a_real_sub_command(capsys):
    (run,) = [b for b in _shell_blocks() if "pytest" not in b and "pip install" in b]
    steps = [s.strip() for s in run.strip().split("&&")]
    assert "pip install -e ." in steps
    last = steps[-1].split()
    assert last[0] == "labkit"
    _help(last[1], capsys)  # a registered sub-command


CASES = _command_table()


def test_the_command_table_is_read():
    names = [c for c, _ in CASES]
    assert len(CASES) >= 10 and {"experiment", "view", "paper-check", "grade"} <= set(names)


@pytest.mark.parametrize("command, text", CASES, ids=[f"{c}-{i}" for i, (c, _) in enumerate(CASES)])
def test_every_command_and_flag_in_the_table_exists(command, text, capsys):
    """Each ``labkit CMD`` is a sub-command, each ``--flag`` it quotes is one of CMD's options, and
    where it lists a flag's choices (``{a,b}`` or ``a|b``) they are CMD's choices."""
    help_text = _help(command, capsys)
    # a command with sub-commands of its own (``labkit bus echo``): their options count too
    for sub in sorted(set(re.findall(rf"\blabkit {command} ([a-z][a-z-]*)", text))):
        help_text += _help(f"{command} {sub}", capsys)
    options = set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", help_text))
    quoted = re.findall(
        r"(?<![\w-])(--[a-z][a-z0-9-]*)(?:[ =]\{?([a-z]+(?:[|,][a-z]+)+)\}?)?", text
    )
    assert quoted or command in ("arm", "fk", "ik", "grade"), f"no flag read from {text!r}"
    for flag, choices in quoted:
        assert flag in options, (
            f"the README quotes {flag} for labkit {command}, which has no such option"
        )
        if choices:
            listed = re.search(re.escape(flag) + r" \{([^}]*)\}", help_text)
            assert listed, f"labkit {command} {flag} takes no fixed choices"
            assert set(re.split(r"[|,]", choices)) == set(listed.group(1).split(","))


def test_every_link_in_the_readme_resolves():
    targets = re.findall(r"\]\(([^)#\s]+)\)", README)
    local = [t for t in targets if not re.match(r"[a-z]+:", t)]
    assert local, "no relative links found"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README links to files that do not exist: {missing}"


def test_the_notebook_table_lists_every_notebook_once():
    linked = re.findall(r"\]\((notebooks/[^)]+\.ipynb)\)", README)
    on_disk = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "notebooks").glob("*.ipynb"))
    assert sorted(linked) == on_disk


def test_the_python_constraint_quoted_is_pyprojects():
    quoted = re.search(r"`requires-python = \"([^\"]+)\"`", README)
    assert quoted, "the README should quote requires-python"
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert quoted.group(1) == pyproject["project"]["requires-python"]
    # the version it names in bold is the one that constraint allows
    (bold,) = re.findall(r"Python \*\*(3\.\d+)\*\* is required", README)
    assert quoted.group(1) == f">={bold},<3.{int(bold.split('.')[1]) + 1}"
