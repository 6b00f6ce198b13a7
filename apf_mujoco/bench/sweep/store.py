"""The output of a sweep: a JSON-lines file, one row per world, locked while written, resumable.

Each finished world is appended as one complete line, flushed and fsynced
(:class:`SweepFile`). Resuming: a sweep whose output already holds rows skips
the worlds found there, so an interrupted sweep rerun with the same options
carries on where it stopped. An incomplete last line (from a write cut short)
is dropped and that world run again. Rows of the same mode written with other
settings (cases per world, optimum, time limit, rules, switched-off
mechanisms) are never mixed with new ones: :class:`SweepError` naming the
setting. A file locked by another sweep is refused too. :func:`read_rows`
reads one or more such files (shards) for summaries.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apf_mujoco.bench.sweep.grid import SweepError, WorldKey, key_of
from apf_mujoco.bench.sweep.rows import SWEEP_FORMAT, _json_safe
from apf_mujoco.output import (
    OutputError,
    WriteError,
    check_writable,
    output_format,
    signals_deferred,
)

#: The output's extension.
OUT_FORMATS: dict[str, str] = {".jsonl": "jsonl"}


def check_output(out: str | os.PathLike[str]) -> Path:
    """``out`` is a ``.jsonl`` path that can be written: :class:`SweepError` otherwise."""
    try:
        output_format(out, OUT_FORMATS, "--out")
        check_writable(out, "--out")
    except OutputError as err:
        raise SweepError("--out", str(err).removeprefix("--out ")) from None
    return Path(out)


def _record_problem(row: Any) -> str | None:
    """Why ``row`` is no sweep row (None when it is one)."""
    if not isinstance(row, dict):
        return "not a JSON object"
    if "sweep_format" not in row:
        return "no 'sweep_format'"
    if row["sweep_format"] != SWEEP_FORMAT:
        return f"sweep_format {row['sweep_format']!r}, this version writes {SWEEP_FORMAT}"
    try:
        key_of(row)
    except (KeyError, TypeError, ValueError):
        return "no world key (mode, family, size, seed, planner, knowledge)"
    if not isinstance(row.get("settings"), dict) or not isinstance(row.get("cases"), list):
        return "no 'settings' or 'cases'"
    return None


@dataclass
class _Contents:
    rows: dict[WorldKey, dict[str, Any]]
    complete_bytes: int  # offset just past the last complete line
    tail_bytes: int  # bytes of an incomplete last line
    duplicates: int


def _parse(stream: Any, shown: str, option: str) -> _Contents:
    """Rows of an open binary sweep file: complete lines only, first row per key."""
    rows: dict[WorldKey, dict[str, Any]] = {}
    offset = 0
    duplicates = 0
    for n, line in enumerate(stream, start=1):
        if not line.endswith(b"\n"):  # a write cut short: the last line only
            return _Contents(rows, offset, len(line), duplicates)
        offset += len(line)
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (ValueError, RecursionError):
            why = "not JSON"
        else:
            why = _record_problem(row)
        if why is not None:
            raise SweepError(
                option,
                f"{shown!r} line {n} is not a sweep row ({why}); give a new file or "
                "one that apf-mujoco sweep wrote",
            )
        key = key_of(row)
        if key in rows:
            duplicates += 1
            continue
        rows[key] = row
    return _Contents(rows, offset, 0, duplicates)


def _check_settings(
    rows: Iterable[Mapping[str, Any]], mode: str, settings: Mapping[str, Any], what: str
) -> None:
    """:class:`SweepError` (``--out``) when a row of ``mode`` has other settings."""
    for row in rows:
        if row["mode"] != mode or row["settings"] == settings:
            continue
        old = row["settings"]
        names = sorted(set(old) | set(settings))
        diff = next(k for k in names if old.get(k) != settings.get(k))
        raise SweepError(
            "--out",
            f"{what} holds {mode}-mode rows written with {diff}={old.get(diff)!r} "
            f"({key_of(row).label()}); this sweep has {diff}={settings.get(diff)!r}; "
            "mixed, their rows would not compare: give another --out, or the same "
            "settings to resume",
        )


class SweepFile:
    """The output of a sweep, open for appending one line per finished world.

    Opening locks the file (another sweep writing it is refused), reads the
    rows already there and drops an incomplete last line. :meth:`append`
    writes one complete line, flushed and fsynced; a signal arriving meanwhile
    waits until the line is written (:func:`~apf_mujoco.output.signals_deferred`),
    and a failed write (a full disk) is cut back off the file.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        shown = str(path)
        self.existed = self.path.exists()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.stream = open(self.path, "a+b")  # noqa: SIM115 (kept open: appended to)
        except OSError as err:
            raise SweepError("--out", f"{shown!r}: cannot open: {err.strerror or err}") from None
        try:
            self._lock(shown)
            self.stream.seek(0)
            try:
                contents = _parse(self.stream, shown, "--out")
            except OSError as err:
                raise SweepError(
                    "--out", f"{shown!r}: cannot read: {err.strerror or err}"
                ) from None
            self.rows = contents.rows
            self.duplicates = contents.duplicates
            self.dropped_tail = contents.tail_bytes
            self.size = contents.complete_bytes
            if contents.tail_bytes:
                self._cut(self.size)
            if not self.existed:
                _fsync_folder(self.path)
        except BaseException:
            self.close()
            raise
        self.written = 0

    def _lock(self, shown: str) -> None:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        try:
            fcntl.flock(self.stream.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(
                "--out", f"{shown!r} is being written by another sweep (it is locked)"
            ) from None
        except OSError:
            return  # a file system without locks

    def _cut(self, size: int) -> None:
        try:
            self.stream.truncate(size)
            self.stream.flush()
            os.fsync(self.stream.fileno())
        except OSError as err:
            raise WriteError("--out", self.path, err.strerror or str(err)) from None

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` as one line (flushed and fsynced)."""
        line = (json.dumps(_json_safe(row), separators=(",", ":"), allow_nan=False) + "\n").encode()
        with signals_deferred():
            try:
                self.stream.write(line)
                self.stream.flush()
                os.fsync(self.stream.fileno())
            except OSError as err:
                with contextlib.suppress(OSError):
                    self.stream.truncate(self.size)
                raise WriteError("--out", self.path, err.strerror or str(err)) from None
            self.size += len(line)
            self.written += 1
        self.rows[key_of(row)] = dict(row)

    def close(self) -> None:
        """Close (and unlock) the file; a file this sweep made but never wrote is removed."""
        stream = getattr(self, "stream", None)
        if stream is None or stream.closed:
            return
        empty = not self.existed and getattr(self, "size", 0) == 0
        stream.close()
        if empty:
            with contextlib.suppress(OSError):
                self.path.unlink()


def _fsync_folder(path: Path) -> None:
    """Make a new file's name durable (its folder's entry), where the OS allows."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(path.parent if str(path.parent) else ".", os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def read_rows(
    paths: Sequence[str | os.PathLike[str]], option: str = "FILE"
) -> tuple[list[dict[str, Any]], list[str]]:
    """The rows of sweep files (for summaries), and notes on what was left out.

    Complete lines only (an incomplete last line is noted, not an error);
    the first row of each key wins (later ones are counted in the notes).
    Rows of one mode with different settings are a :class:`SweepError`.
    """
    rows: dict[WorldKey, dict[str, Any]] = {}
    notes: list[str] = []
    duplicates = 0
    for p in paths:
        shown = str(p)
        try:
            with open(p, "rb") as stream:
                contents = _parse(stream, shown, option)
        except OSError as err:
            raise SweepError(option, f"{shown!r}: cannot read: {err.strerror or err}") from None
        if contents.tail_bytes:
            notes.append(f"{shown}: an incomplete last line ({contents.tail_bytes} bytes) left out")
        duplicates += contents.duplicates
        for key, row in contents.rows.items():
            if key in rows:
                duplicates += 1
                continue
            rows[key] = row
    by_mode: dict[str, Mapping[str, Any]] = {}
    for row in rows.values():
        first = by_mode.setdefault(row["mode"], row["settings"])
        if row["settings"] != first:
            _check_settings([row], row["mode"], first, "the files")
    if duplicates:
        notes.append(f"{duplicates} repeated world(s) left out (the first row of each kept)")
    return list(rows.values()), notes
