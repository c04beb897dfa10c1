"""The ``labkit`` command line: thin wrappers over the package.

Each sub-package that offers commands has a ``cli`` module with ``register(subparsers)``; this
module only gathers them. ``labkit --help`` lists every sub-command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from labkit import __version__
from labkit.errors import LabkitError

#: Modules whose ``register(subparsers)`` adds sub-commands, in the order ``--help`` lists them.
COMMAND_MODULES = [
    "labkit.kinematics.cli",
    "labkit.symbolic.cli",
    "labkit.servo.cli",
    "labkit.sim.cli",
    "labkit.experiment.cli",
    "labkit.viz.cli",
    "labkit.notebooks.cli",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="labkit",
        description="labkit: rebuild, understand and beat a vision-guided picking robot (Du & Xu, 2020).",
    )
    parser.add_argument("--version", action="version", version=f"labkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except LabkitError as exc:
        print(f"labkit {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
