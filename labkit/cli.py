"""The ``labkit`` command line: thin wrappers over the package.

Each sub-package that offers commands has a ``cli`` module with ``register(subparsers)``; this
module only gathers them, and is the command line's one error boundary (:func:`main`).

Sub-commands are lazy: :data:`COMMANDS` names each one, its module and its one-line help, so
``labkit --help`` lists them all without importing any; ``labkit CMD ...`` loads only CMD's
``cli`` module -- from its file, without running its package's ``__init__`` (which pulls in
numpy, numba or sympy) -- and that module imports its implementation inside the command
function. A usage error therefore answers before the scientific stack is loaded.
``tests/test_cli.py`` holds :data:`COMMANDS` equal to what the modules register.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from pathlib import Path

from labkit import __version__
from labkit._cli import Parser, UsageError
from labkit.errors import LabkitError

#: Every sub-command: ``name -> (module whose register() adds it, one-line help)``, in the
#: order ``labkit --help`` lists them. A module's commands are listed in its register() order.
COMMANDS: dict[str, tuple[str, str]] = {
    "arm": ("labkit.kinematics.cli", "print the seed arm's DH table (eq. 3) and its limits"),
    "fk": ("labkit.kinematics.cli", "forward kinematics of one joint vector (eqs. 5-7)"),
    "ik": ("labkit.kinematics.cli", "all 8 closed-form IK branches (eqs. 8-26) of the pose of Q"),
    "urdf": (
        "labkit.kinematics.cli",
        "write an arm's URDF from its DH table (default: the seed arm)",
    ),
    "paper-check": (
        "labkit.symbolic.cli",
        "check the paper's printed eqs. 1-26 against the sympy derivation",
    ),
    "servo": (
        "labkit.servo.cli",
        "run a visual servo law from N random starts and print the statistics",
    ),
    "pick": ("labkit.sim.cli", "run one pick trial on the simulated rig (section 4.1's bench)"),
    "bus": ("labkit.bus.cli", "watch the processes' message bus: echo a key, draw a trace"),
    "map": (
        "labkit.sim.row.cli",
        "drive the greenhouse rows and write a ROS map (map.pgm/yaml)",
    ),
    "localise": ("labkit.sim.row.cli", "localise with a particle filter in a saved map"),
    "row": ("labkit.sim.row.cli", "harvest the greenhouse rows: drive, stop, pick, move on"),
    "experiment": (
        "labkit.experiment.cli",
        "the 200-trial picking experiment: Tables 1 and 2 in simulation",
    ),
    "sweep": (
        "labkit.experiment.cli",
        "success against the level of one fault (open and/or closed loop)",
    ),
    "view": ("labkit.viz.cli", "show the arm in a meshcat 3D scene (live, or exported as HTML)"),
    "exercises": (
        "labkit.notebooks.cli",
        "generate exercises/ from notebooks/ (solutions become stubs)",
    ),
    "grade": (
        "labkit.notebooks.cli",
        "grade notebooks or a class folder (own kernels, time and memory limits) into a gradebook",
    ),
}

#: Modules whose ``register(subparsers)`` adds sub-commands, in the order ``--help`` lists them.
COMMAND_MODULES = list(dict.fromkeys(module for module, _ in COMMANDS.values()))

#: Exit statuses: a usage error or bad input, a run that failed, Ctrl-C (128 + SIGINT).
EXIT_USAGE, EXIT_FAILED, EXIT_INTERRUPTED = 2, 1, 130


def load_command_module(name: str):
    """Import ``labkit.<pkg>.cli`` cheaply: from its file if its package is not imported yet.

    The package's ``__init__`` is not run (the command function imports what it needs later,
    and that import runs it then); the module is entered in :data:`sys.modules` under its own
    name, so a later ``from labkit.<pkg>.cli import ...`` gets this same module.
    """
    if name in sys.modules:
        return sys.modules[name]
    package = name.rpartition(".")[0]
    if package in sys.modules or not package.startswith("labkit."):
        return importlib.import_module(name)
    path = Path(__file__).resolve().parent.joinpath(*name.split(".")[1:]).with_suffix(".py")
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # not a plain file (a zip import): the usual way
        return importlib.import_module(name)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def build_parser(commands=None) -> argparse.ArgumentParser:
    """The ``labkit`` parser; only the sub-commands in ``commands`` (default: all) are built.

    The others are listed by name and help (:data:`COMMANDS`) without importing their module.
    """
    parser = Parser(
        prog="labkit",
        description="labkit: rebuild, understand and beat a vision-guided picking robot "
        "(Du & Xu, 2020).",
        epilog="Errors are one line; `labkit --debug COMMAND ...` shows the full traceback.",
    )
    parser.add_argument("--version", action="version", version=f"labkit {__version__}")
    parser.add_argument("--debug", action="store_true", help="on an error, show the full traceback")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    wanted = set(COMMANDS) if commands is None else set(commands)
    for module in COMMAND_MODULES:
        names = [n for n, (m, _) in COMMANDS.items() if m == module]
        if wanted.intersection(names):
            load_command_module(module).register(sub)
        else:
            for n in names:
                sub.add_parser(n, help=COMMANDS[n][1], add_help=False)
    return parser


def command_in(argv: list[str]) -> str | None:
    """The sub-command named in ``argv`` (the first word that is not a top-level option)."""
    for i, tok in enumerate(argv):
        if tok == "--":
            return argv[i + 1] if i + 1 < len(argv) else None
        if not tok.startswith("-"):
            return tok
    return None


def _one_line(text) -> str:
    return " ".join(str(text).split())


def _say(line: str) -> None:
    try:
        print(_one_line(line), file=sys.stderr, flush=True)
    except OSError:  # stderr is gone too: nothing left to tell
        pass


def _os_error(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else ""
    where += f" -> {exc.filename2}" if exc.filename2 is not None else ""
    what = exc.strerror or str(exc)
    return f"{what}: {where}" if where else what


def main(argv: list[str] | None = None) -> int:
    """Run ``labkit ARGV``; returns the exit status.

    Every error ends as one line on stderr that names the command and says what to do:
    usage errors and bad input (:class:`~labkit.errors.LabkitError`) exit with 2, a run that
    failed (an :class:`OSError`, an unexpected exception) with 1, Ctrl-C with 130.
    ``labkit --debug CMD ...`` shows the traceback instead.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    command = command_in(argv)
    known = command in COMMANDS
    prog = f"labkit {command}" if known else "labkit"
    debug = "--debug" in argv[: argv.index(command)] if known else "--debug" in argv
    try:
        parser = build_parser({command} if known else ())
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        return int(args.func(args) or 0)
    except UsageError:  # the parser printed its line
        return EXIT_USAGE
    except KeyboardInterrupt:
        if debug:
            raise
        _say(f"{prog}: interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `labkit ... | head`: the reader left; say nothing more
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILED
    except LabkitError as exc:
        if debug:
            raise
        _say(f"{prog}: error: {exc}")
        return EXIT_USAGE
    except OSError as exc:
        if debug:
            raise
        _say(f"{prog}: error: {_os_error(exc)}; check the path and that there is room, then retry")
        return EXIT_FAILED
    except Exception as exc:  # noqa: BLE001 - the boundary: no traceback reaches a user
        if debug:
            raise
        _say(
            f"{prog}: internal error: {type(exc).__name__}: {exc}; this is a bug in labkit: "
            f"run `labkit --debug {command or ''} ...` for the traceback and report it"
        )
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
