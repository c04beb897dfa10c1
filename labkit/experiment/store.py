"""The results directory of an experiment: a small store that loses nothing and counts honestly.

::

    DIR/config.json              the options the records belong to (written with the first record)
    DIR/trials.jsonl             one record per trial of the main run, appended as each finishes
    DIR/table1/poses_NN.jsonl    the same for Table 1's rigs calibrated from NN marker views
    DIR/*.rejected.jsonl         records set aside (damaged, duplicated, superseded), with why
    DIR/setups.json              what each rig's set-up gave (calibration); rebuilt if damaged
    DIR/summary.json, report.md  written once, from the records, at the end of a run
    DIR/.lock                    held by the run using DIR (its process id inside)

A record file is read line by line, and a line that is not a record of this run (torn, binary
garbage, zeroed by a crash, not a JSON object, missing or mistyped fields, a trial index outside
the run, a seed that is not its trial's, a second record of a trial) costs that line only: its
bytes are appended with the reason to ``<name>.rejected.jsonl`` next to the file, a warning line
names it on stderr, and the file is rewritten atomically without it (a temporary file, then
:func:`os.replace`), so its trial runs again. No valid record is ever dropped.

Examples
--------
>>> check_record({"trial": 3, "seed": 7, "success": True, "failure": None,
...               "move_to_target_s": 5.1, "target_to_station_s": 3.2, "detail": "",
...               "sim_time_s": 9.0}, trials=3)
'trial 3 is outside this run (trials 0..2)'
"""

from __future__ import annotations

import base64
import fcntl
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from labkit.errors import ConfigurationError

__all__ = [
    "ResultsStore",
    "DirectoryLock",
    "check_record",
    "read_records",
    "load_trials",
    "is_error",
    "ERROR",
    "REJECTED_SUFFIX",
]

#: ``failure`` of a trial whose code raised (a kit bug, not a physical failure of the pick).
ERROR = "error"
#: Set-aside lines of ``NAME.jsonl`` go to ``NAME`` + this suffix.
REJECTED_SUFFIX = ".rejected.jsonl"
#: At most this many warning lines per file; the rest are counted in one more line.
MAX_WARNINGS = 10

_NUMBER = (int, float)
#: Fields every record has: name -> (accepted types, may be None).
REQUIRED_FIELDS = {
    "trial": (int, False),
    "seed": (int, False),
    "success": (bool, False),
    "failure": (str, True),
    "move_to_target_s": (_NUMBER, True),
    "target_to_station_s": (_NUMBER, True),
    "detail": (str, False),
    "sim_time_s": (_NUMBER, False),
}
#: Fields a record may have, checked when present.
OPTIONAL_FIELDS = {
    "n_detections": (int, False),
    "target_kind": (str, True),
    "position_error_mm": (_NUMBER, True),
    "wall_time_s": (_NUMBER, False),
    "traceback": (str, True),
}


def _warn(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def is_error(rec: dict) -> bool:
    """Did this trial's code raise (a kit bug) rather than the pick fail?"""
    return rec.get("failure") == ERROR


def _type_name(types) -> str:
    return {int: "an integer", bool: "true or false", str: "a string"}.get(types, "a number")


def check_record(
    rec, trials: int | None = None, seed_of: Callable[[int], int] | None = None
) -> str | None:
    """Why ``rec`` is not a valid trial record (of a run of ``trials`` trials whose trial ``i``
    has seed ``seed_of(i)``), or None if it is one."""
    if not isinstance(rec, dict):
        kind = {list: "list", str: "string", bool: "boolean", type(None): "null"}.get(
            type(rec), "number"
        )
        return f"a JSON {kind}, not a record (object)"
    for spec, required in ((REQUIRED_FIELDS, True), (OPTIONAL_FIELDS, False)):
        for name, (types, nullable) in spec.items():
            if name not in rec:
                if required:
                    return f"field {name!r} is missing"
                continue
            v = rec[name]
            if v is None and nullable:
                continue
            ok = isinstance(v, types) and (types is bool or not isinstance(v, bool))
            if not ok:
                return f"field {name!r} is {json.dumps(v)[:40]}, expected {_type_name(types)}"
            if isinstance(v, float) and not math.isfinite(v):
                return f"field {name!r} is {v}, expected a finite number"
    if rec["success"] != (rec["failure"] is None):
        return f"success {rec['success']} disagrees with failure {rec['failure']!r}"
    if is_error(rec) and not isinstance(rec.get("traceback"), str):
        return "an error record without its traceback"
    i = rec["trial"]
    if trials is not None and not 0 <= i < trials:
        return f"trial {i} is outside this run (trials 0..{trials - 1})"
    if seed_of is not None and rec["seed"] != seed_of(i):
        return f"seed {rec['seed']} is not the seed of this run's trial {i} ({seed_of(i)})"
    return None


#: How a record line begins (``json.dumps`` of a trial's record puts ``trial`` first).
_TRIAL_PREFIX = re.compile(rb'\s*\{"trial":\s*(-?[0-9]{1,18})\s*,')


def _trial_hint(raw: bytes) -> int | None:
    """The trial index a damaged line begins with, if its start survived (for the warning)."""
    m = _TRIAL_PREFIX.match(raw)
    return int(m.group(1)) if m else None


def _line_problem(raw: bytes) -> tuple[object, str | None]:
    """``(parsed, None)`` or ``(None, why the line is not JSON)``."""
    if raw.strip(b"\0 \t\r") == b"" and b"\0" in raw:
        return None, "a zeroed line (NUL bytes, as a crash or power cut leaves)"
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None, "not text (binary garbage)"
    try:
        return json.loads(text), None
    except json.JSONDecodeError as exc:
        at = " " if exc.msg.endswith(" at") else " at "
        return None, f"not JSON, a torn or garbled line ({exc.msg}{at}column {exc.colno})"


@dataclass
class SetAside:
    """A line taken out of a record file, and why."""

    line: int | None
    raw: bytes
    reason: str
    trial: int | None = None
    #: Warn about it (a superseded error record is expected, not damage).
    damaged: bool = True

    def to_json(self, file: str) -> dict:
        d = dict(file=file, line=self.line, reason=self.reason, set_aside=_now())
        try:
            d["raw"] = self.raw.decode("utf-8")
        except UnicodeDecodeError:
            d["raw_base64"] = base64.b64encode(self.raw).decode("ascii")
        return d


@dataclass
class Reading:
    """What :func:`read_records` found in a record file."""

    #: trial -> record, and trial -> the line's exact bytes (with its newline), in file order.
    records: dict = field(default_factory=dict)
    lines: dict = field(default_factory=dict)
    set_aside: list = field(default_factory=list)
    #: The file must be rewritten (a line was set aside or the last line is torn).
    rewrite: bool = False


def read_records(
    path, trials: int | None = None, seed_of: Callable[[int], int] | None = None
) -> Reading:
    """Read a record file without changing it: the valid records, each trial once, and the lines
    that are not (see the module docstring). A later record of a trial supersedes an error
    record (a trial re-run after an error); any other second record of a trial is set aside."""
    path = Path(path)
    r = Reading()
    if not path.exists():
        return r
    chunks = path.read_bytes().split(b"\n")
    tail = chunks.pop()  # b"" when the file ends with a newline
    where: dict[int, int] = {}
    for no, raw in enumerate(chunks + ([tail] if tail else []), 1):
        if not raw.strip(b" \t\r"):
            r.rewrite |= bool(raw)
            continue
        rec, why = _line_problem(raw)
        if why is None:
            why = check_record(rec, trials, seed_of)
        r.rewrite |= why is None and no == len(chunks) + 1  # a whole last line, its newline lost
        trial = rec.get("trial") if isinstance(rec, dict) else _trial_hint(raw)
        trial = trial if isinstance(trial, int) and not isinstance(trial, bool) else None
        if why is None and trial in r.records:
            if is_error(r.records[trial]):
                old = SetAside(where[trial], r.lines[trial][:-1], "", trial, damaged=False)
                old.reason = f"error record of trial {trial} superseded by its re-run (line {no})"
                r.set_aside.append(old)
                del r.records[trial], r.lines[trial]
            else:
                why = f"a second record of trial {trial} (the first, line {where[trial]}, is kept)"
        if why is not None:
            r.set_aside.append(SetAside(no, raw, why, trial))
            continue
        r.records[trial], r.lines[trial], where[trial] = rec, raw + b"\n", no
    r.rewrite |= bool(r.set_aside)
    return r


def load_trials(path, trials: int | None = None, seed: int | None = None) -> list[dict]:
    """The valid records of a record file (``trials.jsonl``), sorted by trial; read only.

    ``trials`` and ``seed`` (the run's) also check each record's index and scene seed. Lines that
    are not valid records are left out and named on stderr (a run of ``labkit experiment`` into
    that directory sets them aside and runs their trials again).
    """
    from labkit.experiment.config import trial_seed

    seed_of = None if seed is None else (lambda i: trial_seed(seed, i))
    reading = read_records(path, trials, seed_of)
    for s in [s for s in reading.set_aside if s.damaged][:MAX_WARNINGS]:
        _warn(f"warning: {path} line {s.line}: {s.reason}; left out")
    return [reading.records[i] for i in sorted(reading.records)]


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, data: bytes) -> None:
    """Replace ``path`` by ``data`` all at once: a reader (or a crash) sees the old or the new."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _json_bytes(obj) -> bytes:
    return (json.dumps(obj, indent=2, allow_nan=False) + "\n").encode()


class DirectoryLock:
    """An exclusive lock on a results directory, held while one run uses it.

    ``DIR/.lock`` is locked with :func:`fcntl.flock` (the kernel releases it when its process
    ends, however it ends) and holds the owner's process id, so a second run is refused with
    it. A lock file naming a process that no longer holds it (a run that was killed) is taken
    over with a note.
    """

    def __init__(self, directory, warn: Callable[[str], None] = _warn):
        self.path = Path(directory) / ".lock"
        self.warn = warn
        self._fd: int | None = None

    def acquire(self) -> None:
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            owner = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise ConfigurationError(
                f"{self.path.parent} is in use by another labkit experiment (process {owner}); "
                "wait for it to finish (or stop it), or use another --out"
            ) from None
        old = os.pread(fd, 64, 0).decode(errors="replace").strip()
        if old and old != str(os.getpid()):
            self.warn(
                f"note: {self.path}: taking over from process {old}, which no longer holds it "
                "(a run that was stopped before it could let go)"
            )
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        os.ftruncate(self._fd, 0)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()


class ResultsStore:
    """One experiment's results directory, used by one run at a time.

    Parameters
    ----------
    directory : path
        The results directory (created when the store is opened).
    config : dict
        The run's configuration as ``config.json`` stores it.
    groups : dict
        Record group -> its number of trials: ``"main"`` is ``trials.jsonl``, any other name
        ``table1/<name>.jsonl``.
    seed_of : callable
        ``seed_of(i)`` is the scene seed of trial ``i`` (records with another seed are set aside).
    warn : callable
        Where warning and note lines go (stderr).

    Use it as a context manager (``with ResultsStore(...) as store:``): it takes the directory's
    lock, and closes its files and lets go of the lock however the block ends.
    """

    def __init__(self, directory, config: dict, groups: dict, seed_of, warn=_warn):
        self.dir = Path(directory)
        self.config = config
        self.groups = dict(groups)
        self.seed_of = seed_of
        self.warn = warn
        self.lock = DirectoryLock(self.dir, warn)
        self._config_written = False
        self._files: dict = {}
        self._readings: dict[str, Reading] = {}
        self._superseded: dict[str, list] = {}

    # -- the directory -----------------------------------------------------------------------
    def path_of(self, group: str) -> Path:
        return (
            self.dir / "trials.jsonl" if group == "main" else self.dir / "table1" / f"{group}.jsonl"
        )

    @staticmethod
    def rejected_path(path: Path) -> Path:
        return path.with_name(path.name.removesuffix(".jsonl") + REJECTED_SUFFIX)

    def _record_files(self) -> list[Path]:
        """Every record file in the directory (this run's groups or not)."""
        files = [self.dir / "trials.jsonl", *sorted((self.dir / "table1").glob("*.jsonl"))]
        return [p for p in files if p.exists() and not p.name.endswith(REJECTED_SUFFIX)]

    def __enter__(self):
        self.dir.mkdir(parents=True, exist_ok=True)
        self.lock.acquire()
        return self

    def __exit__(self, *exc):
        try:
            for fh in self._files.values():
                fh.close()
            self._files.clear()
        finally:
            self.lock.release()

    # -- the configuration ---------------------------------------------------------------------
    def check_config(self) -> None:
        """Refuse a directory that holds records of other options; otherwise get it ready.

        ``config.json`` is written with the first record, so one left by an attempt that
        recorded no trial (a set-up that failed) does not block a retry with other options.
        Records without a ``config.json`` (it was deleted to start over) are set aside whole.
        """
        path = self.dir / "config.json"
        lines = {p: _count_lines(p) for p in self._record_files()}
        n_lines = sum(lines.values())
        if not path.exists():
            for p, n in lines.items():
                if n:
                    self._set_aside_file(p, "no config.json says which options it belongs to")
            return
        try:
            have = json.loads(path.read_bytes())
            if not isinstance(have, dict):
                raise ValueError(f"it holds a JSON {type(have).__name__}, not an object")
        except (ValueError, UnicodeDecodeError) as exc:
            if n_lines:
                raise ConfigurationError(
                    f"{path} cannot be read ({exc}), so the {n_lines} trial records in "
                    f"{self.dir} cannot be matched to these options: delete {path} to start over "
                    "(the records are kept aside), or use another --out"
                ) from None
            self.warn(
                f"note: {path} cannot be read ({exc}) and no trial was recorded: it is "
                "replaced when this run records its first trial"
            )
            return
        if have == self.config:
            self._config_written = True
            return
        if n_lines:
            want = self.config
            keys = sorted(set(have) | set(want))
            diff = {k: (have.get(k), want.get(k)) for k in keys if have.get(k) != want.get(k)}
            raise ConfigurationError(
                f"{self.dir} holds results of another configuration (differs in {diff}); "
                "choose another --out or delete that directory"
            )
        self.warn(
            f"note: {path} is from an attempt with other options that recorded no trial; "
            "it is replaced when this run records its first trial"
        )

    def _write_config(self) -> None:
        write_atomic(self.dir / "config.json", _json_bytes(self.config))
        self._config_written = True

    # -- records -------------------------------------------------------------------------------
    def load(self, group: str) -> dict:
        """The valid records of ``group`` (trial -> record); anything else in its file is set
        aside, named on stderr, and the file rewritten without it."""
        path = self.path_of(group)
        reading = read_records(path, self.groups[group], self.seed_of)
        if reading.set_aside:
            self._set_aside(path, reading.set_aside)
            damaged = [s for s in reading.set_aside if s.damaged]
            for s in damaged[:MAX_WARNINGS]:
                if s.trial is None or not 0 <= s.trial < self.groups[group]:
                    then = "its trial runs again" if s.trial is None else "not a trial of this run"
                elif s.trial in reading.records:
                    then = f"trial {s.trial} keeps its record"
                else:
                    then = f"trial {s.trial} runs again"
                self.warn(
                    f"warning: {path} line {s.line}: {s.reason}; set aside in "
                    f"{self.rejected_path(path).name}, {then}"
                )
            if len(damaged) > MAX_WARNINGS:
                self.warn(
                    f"warning: {path}: {len(damaged) - MAX_WARNINGS} more lines set aside in "
                    f"{self.rejected_path(path).name}"
                )
        if reading.rewrite:
            write_atomic(path, b"".join(reading.lines.values()))
        self._readings[group] = reading
        return dict(reading.records)

    def append(self, group: str, rec: dict) -> None:
        """Record one trial (the first record also writes ``config.json``). A trial that already
        has an error record gets the new record instead (see :meth:`finish`)."""
        why = check_record(rec, self.groups[group], self.seed_of)
        if why is not None:
            raise ValueError(f"not a valid record of this run: {why}")
        if not self._config_written:
            self._write_config()
        reading = self._readings.setdefault(group, Reading())
        line = (json.dumps(rec, allow_nan=False) + "\n").encode()
        i = rec["trial"]
        if i in reading.records:
            if not is_error(reading.records[i]):
                raise ValueError(f"trial {i} of {group} is already recorded")
            self._superseded.setdefault(group, []).append(
                SetAside(
                    None,
                    reading.lines[i][:-1],
                    f"error record of trial {i} superseded by its re-run",
                    i,
                    damaged=False,
                )
            )
        if group not in self._files:
            path = self.path_of(group)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._files[group] = open(path, "ab")
        fh = self._files[group]
        fh.write(line)
        fh.flush()
        os.fsync(fh.fileno())
        reading.records[i], reading.lines[i] = rec, line

    def finish(self) -> None:
        """Take the error records that re-runs superseded out of the record files (set aside)."""
        for group, old in self._superseded.items():
            if group in self._files:
                self._files.pop(group).close()
            path = self.path_of(group)
            self._set_aside(path, old)
            write_atomic(path, b"".join(self._readings[group].lines.values()))
        self._superseded.clear()

    def _set_aside(self, path: Path, entries: list) -> None:
        lines = b"".join((json.dumps(s.to_json(path.name)) + "\n").encode() for s in entries)
        with open(self.rejected_path(path), "ab") as fh:
            fh.write(lines)
            fh.flush()
            os.fsync(fh.fileno())

    def _set_aside_file(self, path: Path, reason: str) -> None:
        chunks = [c for c in path.read_bytes().split(b"\n")]
        entries = [
            SetAside(no, raw, reason, damaged=False)
            for no, raw in enumerate(chunks, 1)
            if raw.strip()
        ]
        self._set_aside(path, entries)
        write_atomic(path, b"")
        self.warn(
            f"warning: {path}: {len(entries)} records set aside in "
            f"{self.rejected_path(path).name} ({reason}); starting over"
        )

    # -- side files ----------------------------------------------------------------------------
    def read_setups(self, wanted: dict) -> dict:
        """The entries of ``setups.json`` made from the set-up inputs ``wanted[group]``; a
        damaged file or entry is named on stderr and left out (its set-up is computed again)."""
        path = self.dir / "setups.json"
        if not path.exists():
            return {}
        try:
            have = json.loads(path.read_bytes())
            if not isinstance(have, dict):
                raise ValueError(f"it holds a JSON {type(have).__name__}, not an object")
        except (ValueError, UnicodeDecodeError) as exc:
            self.warn(f"warning: {path} cannot be read ({exc}); the set-ups are computed again")
            return {}
        out = {}
        for group, inputs in wanted.items():
            entry = have.get(group)
            if entry is None:
                continue
            why = _setup_problem(entry, inputs)
            if why is None:
                out[group] = entry
            else:
                self.warn(f"warning: {path}: {group}: {why}; its set-up is computed again")
        return out

    def write_setups(self, entries: dict) -> None:
        """Write ``setups.json`` (all of this run's groups)."""
        write_atomic(self.dir / "setups.json", _json_bytes(entries))

    def write_summary(self, summary: dict) -> None:
        write_atomic(self.dir / "summary.json", _json_bytes(summary))


#: What a ``setups.json`` entry holds (besides its inputs and ``T_BC``).
SETUP_NUMBERS = (
    "calibration_poses",
    "markers_seen",
    "reprojection_rms_px",
    "calibration_sim_s",
    "training_sim_s",
    "T_BC_error_mm",
    "T_BC_error_deg",
)


def _setup_problem(entry, inputs: dict) -> str | None:
    if not isinstance(entry, dict):
        return "not an object"
    if entry.get("inputs") != inputs:
        return "made with other set-up inputs"
    for k in SETUP_NUMBERS:
        v = entry.get(k)
        if isinstance(v, bool) or not isinstance(v, _NUMBER) or not math.isfinite(v):
            return f"{k} is {v!r}, expected a finite number"
    T = entry.get("T_BC")
    rows_ok = isinstance(T, list) and len(T) == 4
    if not rows_ok or not all(
        isinstance(row, list)
        and len(row) == 4
        and all(isinstance(v, _NUMBER) and math.isfinite(v) for v in row)
        for row in T
    ):
        return "T_BC is not a 4x4 matrix of numbers"
    return None


def _count_lines(path: Path) -> int:
    return sum(1 for raw in path.read_bytes().split(b"\n") if raw.strip())
