"""The command line's shared pieces, written once: argument types, path checks, the parser class.

Every ``labkit`` sub-command builds its options from these, so a bad value gets the same clean
answer everywhere: one line on stderr that names the option and says what to do, exit status 2,
and no work started. This module imports nothing heavy (no numpy): ``labkit --help`` and usage
errors answer before the kit's scientific stack is loaded.

Argument types (``type=`` callables for :meth:`argparse.ArgumentParser.add_argument`):

==========================  =====================================================================
``finite_float``            any finite number (``nan`` and ``inf`` are refused)
``nonnegative_float``       a finite number >= 0
``positive_float``          a finite number > 0
``probability``             a number in [0, 1)
``float_in(lo, hi, ...)``   a finite number in a range (open or closed at either end)
``integer``                 a whole number written as one (``2.7`` and ``3.0`` are refused)
``count(lo, hi, ...)``      a whole number in [lo, hi]; hi is a named bound (:data:`MAX_TRIALS`)
``seed``                    a whole number in [0, :data:`MAX_SEED`]
``timeout``                 seconds: finite, > 0, at most :data:`MAX_TIMEOUT_S`
``output_file(...)``        a file path that can be written (checked before any work)
``output_dir``              a directory path that can be written (checked before any work)
``input_file(...)``         an existing, readable, non-empty file
``input_dir(...)``          an existing directory
``scheduler_address``       a Dask scheduler's address (``tcp://10.0.0.5:8786``, ``host:8786``)
``cluster``                 a Dask cluster this command starts: ``local:N`` (N workers here)
``fault_at(names, max_s)``  ``PROCESS@SIM_SECONDS``: a process to kill at a simulated time
``tcp_port(span)``          the first of ``span`` consecutive unprivileged TCP ports
==========================  =====================================================================

:func:`add_where_arguments` adds the three options that say where work runs (``--workers``,
``--scheduler``, ``--cluster``; at most one of them) to any command that runs many tasks.

Examples
--------
>>> parser = Parser(prog="labkit demo")
>>> _ = parser.add_argument("x", type=finite_float)
>>> _ = parser.add_argument("--starts", type=count(1, 100, what="starts"))
>>> parser.parse_args(["-1e-3", "--starts", "7"])
Namespace(x=-0.001, starts=7)
>>> count(1, 100, what="starts")("2.7")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: expected a whole number of starts, got '2.7'
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
from pathlib import Path

from labkit.errors import ConfigurationError

__all__ = [
    "MAX_WORKERS",
    "MAX_TRIALS",
    "MAX_STARTS",
    "MAX_SEED",
    "MAX_TIMEOUT_S",
    "FIGURE_SUFFIXES",
    "TRIAL_WALL_S",
    "SERVO_START_BYTES",
    "Parser",
    "UsageError",
    "finite_float",
    "nonnegative_float",
    "positive_float",
    "probability",
    "float_in",
    "integer",
    "count",
    "fault_at",
    "tcp_port",
    "seed",
    "timeout",
    "output_file",
    "output_dir",
    "input_file",
    "input_dir",
    "require_output_dir",
    "require_output_file",
    "scheduler_address",
    "scheduler_address_problem",
    "cluster",
    "cluster_problem",
    "add_where_arguments",
    "SCHEDULER_SCHEMES",
    "DEFAULT_SCHEDULER_PORT",
]

#: Most worker processes a command may start: four per core (64 if the core count is unknown).
MAX_WORKERS = 4 * (os.cpu_count() or 16)
#: Most trials one ``labkit experiment`` / ``labkit sweep`` run may ask for.
MAX_TRIALS = 100_000
#: Wall seconds one bench trial takes on one core (README, ``benchmarks/rig.py``: 0.16 s per
#: trial, plus the rig's share of set-up); used to say what a refused trial count would cost.
TRIAL_WALL_S = 0.2
#: Most random starts one ``labkit servo`` run may ask for (every start keeps its history).
MAX_STARTS = 10_000
#: Bytes of history one servo start keeps: up to 401 iterations of 29 float64 values
#: (pixels, errors, twist, joint rates and joints; :func:`labkit.servo.sim.simulate`).
SERVO_START_BYTES = 401 * 29 * 8
#: Largest seed: seeds are stored as int64 in results and recordings.
MAX_SEED = 2**63 - 1
#: Longest timeout any command accepts, seconds (a week).
MAX_TIMEOUT_S = 7 * 24 * 3600.0

#: File suffixes a matplotlib figure can be saved as (``--plot PATH``).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff")

# A negative number as argparse should read it: a value, not an option. argparse's own pattern
# (``^-\d+$|^-\d*\.\d+$``) misses scientific notation (``-1e-3``, ``-1E+2``), ``-5.`` and the
# non-finite spellings, which must reach the type check to be refused with a clear message.
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:\d+\.?\d*(?:e[-+]?\d+)?|\.\d+(?:e[-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE
)
_INTEGER = re.compile(r"^\s*[-+]?[0-9]+\s*$")


class UsageError(SystemExit):
    """Raised by :meth:`Parser.error` after it printed its one line; exit status 2.

    A :class:`SystemExit` so that a parser used outside :func:`labkit.cli.main` still exits
    with argparse's status; ``main`` catches it and returns 2.
    """

    def __init__(self, message: str):
        super().__init__(2)
        self.message = message


class Parser(argparse.ArgumentParser):
    """:class:`argparse.ArgumentParser` that reads ``-1e-3`` as a number and errs on one line.

    Sub-parsers made by :meth:`add_subparsers` are of this class too (argparse's default).

    >>> p = Parser(prog="labkit fk")
    >>> _ = p.add_argument("q", nargs=2, type=float)
    >>> p.parse_args(["-1e-3", "-.5"]).q
    [-0.001, -0.5]
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):
        """Print ``PROG: error: MESSAGE (see `PROG --help`)`` as one line and exit with 2."""
        message = " ".join(str(message).split())
        line = f"{self.prog}: error: {message} (see `{self.prog} --help`)"
        print(line, file=sys.stderr)
        raise UsageError(line)


# -- numbers ------------------------------------------------------------------------------------
def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def float_in(
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
):
    """A ``type=`` callable: a finite float in ``[lo, hi]`` (``(lo, ...`` with ``lo_open``).

    >>> float_in(0, 1, hi_open=True)("0.25")
    0.25
    >>> float_in(0, 1, hi_open=True)("1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a number >= 0 and < 1, got '1'
    """
    parts = []
    if math.isfinite(lo):
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if math.isfinite(hi):
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    what = "a number " + " and ".join(parts) if parts else "a finite number"
    suffix = f" {unit}" if unit else ""

    def parse(text: str) -> float:
        x = _number(text)
        if not math.isfinite(x):
            raise argparse.ArgumentTypeError(
                f"expected {what}{suffix}, got {text!r} (NaN and infinity are not allowed)"
            )
        below = x <= lo if lo_open else x < lo
        above = x >= hi if hi_open else x > hi
        if below or above:
            raise argparse.ArgumentTypeError(f"expected {what}{suffix}, got {text!r}")
        return x

    parse.__name__ = "number"
    return parse


#: Any finite number.
finite_float = float_in()
#: A finite number >= 0.
nonnegative_float = float_in(0.0)
#: A finite number > 0.
positive_float = float_in(0.0, lo_open=True)
#: A probability that something is lost: in [0, 1) (1 would lose everything).
probability = float_in(0.0, 1.0, hi_open=True)
#: Seconds: finite, > 0, at most :data:`MAX_TIMEOUT_S`.
timeout = float_in(0.0, MAX_TIMEOUT_S, lo_open=True, unit="seconds")


def _whole(text: str, what: str) -> int:
    if not isinstance(text, str) or not _INTEGER.match(text):
        raise argparse.ArgumentTypeError(f"expected a whole number{what}, got {text!r}")
    try:
        return int(text)
    except ValueError:  # more digits than Python converts
        raise argparse.ArgumentTypeError(f"expected a whole number{what}, got {text!r}") from None


def integer(text: str) -> int:
    """A whole number written as one: ``"3"`` and ``"-3"``, not ``"2.7"``, ``"3.0"`` or ``"1e3"``.

    >>> integer("-3")
    -3
    """
    return _whole(text, "")


def count(lo: int, hi: int, *, what: str = "", cost=None, bound_name: str = ""):
    """A ``type=`` callable: a whole number in ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : int
        The allowed range; ``hi`` should be a named constant (:data:`MAX_TRIALS` ...).
    what : str
        What is counted ("trials"), for the messages.
    cost : callable, optional
        ``cost(n)`` says what ``n`` would cost ("about 5.6 h on one core"), added to the message
        when ``n > hi`` so the student sees why the bound is there.
    bound_name : str
        The constant's name, shown in the message (``"labkit._cli.MAX_TRIALS"``).

    >>> count(1, 10, what="starts")("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a number of starts >= 1, got 0
    """
    of = f" of {what}" if what else ""
    things = f" {what}" if what else ""

    def parse(text: str) -> int:
        n = _whole(text, of)
        if n < lo:
            raise argparse.ArgumentTypeError(f"expected a number{of} >= {lo}, got {n}")
        if n > hi:
            why = f"; {n}{things} would {cost(n)}" if cost is not None else ""
            named = f" ({bound_name})" if bound_name else ""
            raise argparse.ArgumentTypeError(
                f"expected a number{of} <= {hi}{named}, got {n}{why}; split the run into parts"
            )
        return n

    parse.__name__ = "count"
    return parse


def seed(text: str) -> int:
    """A random seed: a whole number in [0, :data:`MAX_SEED`] (numpy takes no negative seed).

    >>> seed("7")
    7
    >>> seed("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: seed must be a non-negative integer, got '-1'; any of 0, 1, 2, ...
    """
    msg = f"seed must be a non-negative integer, got {text!r}; any of 0, 1, 2, ... will do"
    try:
        n = _whole(text, "")
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(msg) from None
    if not 0 <= n <= MAX_SEED:
        raise argparse.ArgumentTypeError(msg if n < 0 else f"seed must be at most 2**63 - 1: {msg}")
    return n


#: The lowest port a user may name (below it ports are privileged) and the highest.
MIN_PORT, MAX_PORT = 1024, 65535


def tcp_port(span: int = 1):
    """A ``type=`` callable: the first of ``span`` consecutive unprivileged TCP ports.

    >>> tcp_port(5)("7400")
    7400
    >>> tcp_port(5)("65534")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a TCP port in [1024, 65531] (and the next 4), got '65534'
    """
    hi = MAX_PORT - span + 1
    more = f" (and the next {span - 1})" if span > 1 else ""

    def parse(text: str) -> int:
        try:
            n = _whole(text, "")
        except argparse.ArgumentTypeError:
            n = -1
        if not MIN_PORT <= n <= hi:
            raise argparse.ArgumentTypeError(
                f"expected a TCP port in [{MIN_PORT}, {hi}]{more}, got {text!r}"
            )
        return n

    return parse


def fault_at(processes, max_s: float):
    """A ``type=`` callable: ``PROCESS@SIM_SECONDS`` (``arm@2.5``), a process of
    ``processes`` killed at that simulated time (finite, in ``[0, max_s]``); returns
    ``(process, seconds)``.

    >>> fault_at(("arm", "mobile"), 30.0)("arm@2.5")
    ('arm', 2.5)
    >>> fault_at(("arm", "mobile"), 30.0)("gantry@2")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected PROCESS@SIM_SECONDS (PROCESS: arm, mobile), got 'gantry@2'
    """
    names = ", ".join(processes)

    def parse(text: str):
        what, at, when = str(text).partition("@")
        if not at or what not in processes:
            raise argparse.ArgumentTypeError(
                f"expected PROCESS@SIM_SECONDS (PROCESS: {names}), got {text!r}"
            )
        try:
            t = float(when)
        except ValueError:
            t = math.nan
        if not (math.isfinite(t) and 0.0 <= t <= max_s):
            raise argparse.ArgumentTypeError(
                f"expected PROCESS@SIM_SECONDS with SIM_SECONDS a number in [0, {max_s:g}] "
                f"(simulated s), got {text!r}"
            )
        return what, t

    return parse


def trial_cost(n: int) -> str:
    """What ``n`` bench trials would cost, for :func:`count`'s message."""
    hours = n * TRIAL_WALL_S / 3600.0
    return f"take about {hours:.3g} h on one core"


def servo_start_cost(n: int) -> str:
    """What ``n`` servo starts would cost, for :func:`count`'s message."""
    return f"need about {n * SERVO_START_BYTES / 1e9:.3g} GB of memory for their histories"


# -- paths --------------------------------------------------------------------------------------
def _path_problem(text) -> str | None:
    if not isinstance(text, str) or not text.strip():
        return f"expected a path, got {text!r}"
    if "\0" in text:
        return f"a path cannot contain a NUL byte: {text!r}"
    return None


def _nearest_existing(p: Path) -> Path:
    a = p.parent
    while not a.exists() and a != a.parent:
        a = a.parent
    return a


def _dir_problem(d: Path, target: str) -> str | None:
    """Why files cannot be created in existing directory ``d`` (None if they can)."""
    try:  # O_TMPFILE where it works: nothing appears in d, even for a moment
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as exc:
        why = exc.strerror or exc
        return f"cannot write {target}: {d} is not writable ({why}); choose another place"
    return None


def output_file_problem(text, suffixes: tuple[str, ...] = ()) -> str | None:
    """Why ``text`` cannot be written as a file (None if it can); writes nothing.

    >>> output_file_problem("/proc/version/x")
    'cannot write /proc/version/x: /proc/version is a file, not a directory'
    """
    why = _path_problem(text)
    if why:
        return why
    if suffixes and not text.lower().endswith(tuple(s.lower() for s in suffixes)):
        return f"give a path ending in {' or '.join(suffixes)}, got {text!r}"
    p = Path(text).expanduser()
    try:
        if p.is_dir():
            example = p / ("out" + (suffixes[0] if suffixes else ""))
            return f"{text} is a directory; give a file path (e.g. {example})"
        if p.exists():
            if p.is_file():
                try:
                    fd = os.open(p, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK)
                except OSError as exc:
                    return f"cannot write {text}: {exc.strerror or exc}; choose another path"
                os.close(fd)
            elif not os.access(p, os.W_OK):
                return f"cannot write {text}: permission denied; choose another path"
            return None
        a = _nearest_existing(p)
        if not a.is_dir():
            return f"cannot write {text}: {a} is a file, not a directory"
        return _dir_problem(a, text)
    except OSError as exc:
        return f"cannot write {text}: {exc.strerror or exc}"


def output_dir_problem(text) -> str | None:
    """Why ``text`` cannot be (or be made) a writable directory (None if it can); writes nothing.

    >>> output_dir_problem("/proc/version")
    '/proc/version is a file, not a directory; give a directory path'
    """
    why = _path_problem(text)
    if why:
        return why
    p = Path(text).expanduser()
    try:
        if p.exists():
            if not p.is_dir():
                return f"{text} is a file, not a directory; give a directory path"
            return _dir_problem(p, text)
        a = _nearest_existing(p)
        if not a.is_dir():
            return f"cannot create directory {text}: {a} is a file, not a directory"
        return _dir_problem(a, text)
    except OSError as exc:
        return f"cannot write {text}: {exc.strerror or exc}"


def input_file_problem(text, what: str = "") -> str | None:
    """Why ``text`` cannot be read as a non-empty file (None if it can).

    >>> input_file_problem("/no/such/file.npz")
    'no such file: /no/such/file.npz'
    """
    why = _path_problem(text)
    if why:
        return why
    p = Path(text).expanduser()
    hint = f" (expected {what})" if what else ""
    try:
        if not p.exists():
            return f"no such file: {text}{hint}"
        if p.is_dir():
            return f"{text} is a directory, not a file{hint}"
        with open(p, "rb") as f:
            if not f.read(1):
                return f"{text} is empty{hint}"
    except OSError as exc:
        return f"cannot read {text}: {exc.strerror or exc}"
    return None


def input_dir_problem(text, what: str = "") -> str | None:
    """Why ``text`` is not an existing directory (None if it is).

    >>> input_dir_problem("/proc/version")
    '/proc/version is a file, not a directory'
    """
    why = _path_problem(text)
    if why:
        return why
    p = Path(text).expanduser()
    hint = f" (expected {what})" if what else ""
    try:
        if not p.exists():
            return f"no such directory: {text}{hint}"
        if not p.is_dir():
            return f"{text} is a file, not a directory{hint}"
    except OSError as exc:
        return f"cannot read {text}: {exc.strerror or exc}"
    return None


def input_dir(what: str = ""):
    """A ``type=`` callable: an existing directory (``what`` it should hold)."""

    def parse(text: str) -> str:
        why = input_dir_problem(text, what)
        if why:
            raise argparse.ArgumentTypeError(why)
        return text

    parse.__name__ = "path"
    return parse


def output_file(*suffixes: str):
    """A ``type=`` callable: a file path that can be written, optionally with one of ``suffixes``.

    Checks, before any work: the path is not a directory, its nearest existing parent is a
    directory (not a file), and files can be created there (or the file is writable).
    """

    def parse(text: str) -> str:
        why = output_file_problem(text, suffixes)
        if why:
            raise argparse.ArgumentTypeError(why)
        return text

    parse.__name__ = "path"
    return parse


def output_dir(text: str) -> str:
    """A ``type=`` callable: a directory that exists or can be created, and can be written."""
    why = output_dir_problem(text)
    if why:
        raise argparse.ArgumentTypeError(why)
    return text


def input_file(what: str = ""):
    """A ``type=`` callable: an existing, readable, non-empty file (``what`` it should be)."""

    def parse(text: str) -> str:
        why = input_file_problem(text, what)
        if why:
            raise argparse.ArgumentTypeError(why)
        return text

    parse.__name__ = "path"
    return parse


def require_output_dir(path, option: str) -> None:
    """:func:`output_dir`'s check for a path computed after parsing (a default, a mode)."""
    why = output_dir_problem(str(path))
    if why:
        raise ConfigurationError(f"argument {option}: {why}")


def require_output_file(path, option: str) -> None:
    """:func:`output_file`'s check for a path computed after parsing (a default)."""
    why = output_file_problem(str(path))
    if why:
        raise ConfigurationError(f"argument {option}: {why}")


# -- where work runs ------------------------------------------------------------------------------
#: Transports a Dask scheduler address may name (``distributed.comm``'s registry).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")
#: The port ``dask scheduler`` listens on unless told otherwise.
DEFAULT_SCHEDULER_PORT = 8786
_ADDRESS = re.compile(
    r"^(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[^:/\s\[\]]+)(?::(?P<port>[^/\s]*))?/?$"
)


def scheduler_address_problem(text) -> str | None:
    """Why ``text`` is not a Dask scheduler address, or None.

    >>> scheduler_address_problem("tcp://10.0.0.5:8786") is None
    True
    >>> scheduler_address_problem("tcp://10.0.0.5:87860")
    'port 87860 of tcp://10.0.0.5:87860 is not in 1..65535'
    """
    if not isinstance(text, str) or not text.strip():
        return f"expected a Dask scheduler address such as tcp://10.0.0.5:{DEFAULT_SCHEDULER_PORT}"
    m = _ADDRESS.match(text.strip())
    if m is None:
        return (
            f"{text!r} is not a Dask scheduler address; give one such as "
            f"tcp://10.0.0.5:{DEFAULT_SCHEDULER_PORT} (what `dask scheduler` prints)"
        )
    scheme = (m["scheme"] or "tcp").lower()
    if scheme not in SCHEDULER_SCHEMES:
        return f"{text!r}: {scheme}:// is not a Dask transport; use one of " + ", ".join(
            f"{s}://" for s in SCHEDULER_SCHEMES
        )
    port = m["port"]
    if scheme != "inproc" and port is not None:
        if not port.isdigit() or not 1 <= int(port) <= 65535:
            return f"port {port} of {text} is not in 1..65535"
    return None


def scheduler_address(text: str) -> str:
    """A Dask scheduler's address, normalised: ``tcp://`` when no transport is named, the
    default port (:data:`DEFAULT_SCHEDULER_PORT`) when none is given.

    >>> scheduler_address("10.0.0.5")
    'tcp://10.0.0.5:8786'
    >>> scheduler_address("http://10.0.0.5:8787")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: 'http://10.0.0.5:8787': http:// is not a Dask transport; use ...
    """
    why = scheduler_address_problem(text)
    if why:
        raise argparse.ArgumentTypeError(why)
    m = _ADDRESS.match(text.strip())
    scheme = (m["scheme"] or "tcp").lower()
    if scheme == "inproc":
        return text.strip()
    port = m["port"] or str(DEFAULT_SCHEDULER_PORT)
    return f"{scheme}://{m['host']}:{port}"


def cluster_problem(text) -> str | None:
    """Why ``text`` is not a cluster this command can start (``local:N``), or None.

    >>> cluster_problem("local:0")
    "expected local:N with N workers in 1..., got 'local:0'"
    """
    example = "local:2 (a Dask LocalCluster of 2 worker processes on this machine)"
    if not isinstance(text, str):
        return f"expected a cluster such as {example}"
    kind, sep, n = text.strip().partition(":")
    if kind != "local" or not sep:
        return (
            f"{text!r} is not a cluster labkit can start; give {example}, or --scheduler ADDRESS "
            "for a running one (a SLURM cluster: see the README, dask-jobqueue)"
        )
    if not _INTEGER.match(n) or not 1 <= int(n) <= MAX_WORKERS:
        return f"expected local:N with N workers in 1..{MAX_WORKERS}, got {text!r}"
    return None


def cluster(text: str) -> int:
    """``local:N``: the number of workers of a Dask ``LocalCluster`` the command starts.

    >>> cluster("local:2")
    2
    >>> cluster("slurm:4")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: 'slurm:4' is not a cluster labkit can start; give local:2 ...
    """
    why = cluster_problem(text)
    if why:
        raise argparse.ArgumentTypeError(why)
    return int(text.strip().partition(":")[2])


def add_where_arguments(
    parser,
    *,
    workers_help: str,
    max_workers: int = MAX_WORKERS,
    bound_name: str = "labkit._cli.MAX_WORKERS",
) -> None:
    """Add ``--workers N`` (at most ``max_workers``, a constant named ``bound_name``),
    ``--scheduler ADDRESS`` and ``--cluster local:N`` -- at most one of them -- to ``parser``
    (a parser or an argument group); :func:`labkit.executor.where_from_args` reads them back.
    """
    g = parser.add_mutually_exclusive_group()
    g.add_argument(
        "--workers",
        type=count(1, max_workers, what="workers", bound_name=bound_name),
        default=None,
        metavar="N",
        help=workers_help,
    )
    g.add_argument(
        "--scheduler",
        type=scheduler_address,
        default=None,
        metavar="ADDRESS",
        help="run on a running Dask scheduler's workers (e.g. tcp://10.0.0.5:8786)",
    )
    g.add_argument(
        "--cluster",
        type=cluster,
        default=None,
        metavar="local:N",
        help="start a Dask LocalCluster of N worker processes here for this run",
    )
