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

Every line read back is checked field by field
(:func:`~apf_mujoco.bench.sweep.rows.row_problem`): a line that is no sweep
row is a :class:`SweepError` naming the file, the line and the field. Only
regular files are read (a FIFO or a device is refused, never waited on), and
no line longer than :data:`MAX_LINE_BYTES`.

A write that fails (a full disk: ``ENOSPC``, a file-size limit) is cut back
off the file, so the file still ends at its last complete line; the
:class:`~apf_mujoco.output.WriteError` names the file and the reason, and
the same sweep run again (once there is room) resumes from there.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apf_mujoco.bench.sweep.grid import SweepError, WorldKey, key_of
from apf_mujoco.bench.sweep.rows import _json_safe, row_problem
from apf_mujoco.output import (
    OutputError,
    WriteError,
    check_writable,
    output_format,
    signals_deferred,
)

#: The output's extension.
OUT_FORMATS: dict[str, str] = {".jsonl": "jsonl"}
#: The longest line read from a sweep file (bytes); a row of 1000 driven cases
#: takes a few MB.
MAX_LINE_BYTES = 64 << 20


def check_output(out: str | os.PathLike[str]) -> Path:
    """``out`` is a ``.jsonl`` path that can be written: :class:`SweepError` otherwise."""
    try:
        output_format(out, OUT_FORMATS, "--out")
        check_writable(out, "--out")
    except OutputError as err:
        raise SweepError("--out", str(err).removeprefix("--out ")) from None
    return Path(out)


@dataclass
class _Contents:
    rows: dict[WorldKey, dict[str, Any]]
    complete_bytes: int  # offset just past the last complete line
    tail_bytes: int  # bytes of an incomplete last line
    duplicates: int


def _parse(stream: Any, shown: str, option: str) -> _Contents:
    """Rows of an open binary sweep file: complete lines only, first row per key;
    :class:`SweepError` (``option``) naming the line and field of one that is no row."""
    rows: dict[WorldKey, dict[str, Any]] = {}
    offset = 0
    duplicates = 0
    n = 0
    while line := stream.readline(MAX_LINE_BYTES + 1):
        n += 1
        if len(line) > MAX_LINE_BYTES:
            why = f"longer than {MAX_LINE_BYTES} bytes"
        elif not line.endswith(b"\n"):  # a write cut short: the last line only
            return _Contents(rows, offset, len(line), duplicates)
        elif not line.strip():
            offset += len(line)
            continue
        else:
            try:
                row = json.loads(line)
            except (ValueError, RecursionError):
                why = "not JSON"
            else:
                why = row_problem(row)
        if why is not None:
            hint = "give a new file or one" if option == "--out" else "give files"
            raise SweepError(
                option,
                f"{shown!r} line {n} is not a sweep row ({why}); {hint} that apf-mujoco "
                "sweep wrote",
            )
        offset += len(line)
        key = key_of(row)
        if key in rows:
            duplicates += 1
            continue
        rows[key] = row
    return _Contents(rows, offset, 0, duplicates)


_MISSING = object()


def _first_difference(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """The first setting (by name) whose value differs between two unequal settings."""
    names = sorted(set(old) | set(new))
    return next((k for k in names if old.get(k, _MISSING) != new.get(k, _MISSING)), names[0])


def _check_settings(
    rows: Iterable[Mapping[str, Any]], mode: str, settings: Mapping[str, Any], what: str
) -> None:
    """:class:`SweepError` (``--out``) when a row of ``mode`` has other settings."""
    for row in rows:
        if row["mode"] != mode or row["settings"] == settings:
            continue
        old = row["settings"]
        diff = _first_difference(old, settings)
        raise SweepError(
            "--out",
            f"{what} holds {mode}-mode rows written with {diff}={old.get(diff)!r} "
            f"({key_of(row).label()}); this sweep has {diff}={settings.get(diff)!r}; "
            "mixed, their rows would not compare: give another --out, or the same "
            "settings to resume",
        )


def _check_same_settings(rows: Iterable[Mapping[str, Any]], option: str) -> None:
    """:class:`SweepError` (``option``) when rows of one mode have different settings."""
    first: dict[str, Mapping[str, Any]] = {}
    for row in rows:
        one = first.setdefault(row["mode"], row)
        if row["settings"] == one["settings"]:
            continue
        diff = _first_difference(one["settings"], row["settings"])
        raise SweepError(
            option,
            f"the files hold {row['mode']}-mode rows written with "
            f"{diff}={one['settings'].get(diff)!r} ({key_of(one).label()}) and with "
            f"{diff}={row['settings'].get(diff)!r} ({key_of(row).label()}); mixed, their "
            "rows would not compare: summarise the files of each setting apart (one "
            "sweep-summary each)",
        )


def _open_regular(path: str | os.PathLike[str], flags: int, shown: str, option: str) -> int:
    """A descriptor of the regular file at ``path``, opened without blocking (a FIFO
    opens at once and is refused, never read); :class:`SweepError` otherwise."""
    try:
        fd = os.open(
            path, flags | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0), 0o666
        )
    except FileNotFoundError:
        raise SweepError(option, f"{shown!r}: no such file") from None
    except OSError as err:
        raise SweepError(option, f"{shown!r}: cannot open: {err.strerror or err}") from None
    except ValueError:  # a NUL in the name
        raise SweepError(option, f"{shown!r}: not a valid file name") from None
    try:
        mode = os.fstat(fd).st_mode
    except OSError as err:
        os.close(fd)
        raise SweepError(option, f"{shown!r}: cannot open: {err.strerror or err}") from None
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file (a FIFO or a device)"
        raise SweepError(option, f"{shown!r} is {kind}; give a sweep file (.jsonl)")
    with contextlib.suppress(OSError, AttributeError, ImportError):  # blocking I/O from now on
        import fcntl

        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    return fd


def _write_all(fd: int, data: bytes) -> None:
    """Write every byte of ``data`` (``os.write`` may write fewer)."""
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        if n <= 0:  # no progress, no error: as a full disk
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        view = view[n:]


class SweepFile:
    """The output of a sweep, open for appending one line per finished world.

    Opening locks the file (another sweep writing it is refused), reads the
    rows already there and drops an incomplete last line. :meth:`append`
    writes one complete line, unbuffered, then fsyncs it; a signal arriving
    meanwhile waits until the line is written
    (:func:`~apf_mujoco.output.signals_deferred`), and a failed write (a full
    disk) is cut back off the file, which so ends at its last complete line.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        shown = str(path)
        self.fd: int | None = None
        self.existed = self.path.exists()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise SweepError("--out", f"{shown!r}: cannot open: {err.strerror or err}") from None
        flags = os.O_RDWR | os.O_CREAT | os.O_APPEND
        self.fd = _open_regular(self.path, flags, shown, "--out")
        try:
            self._lock(shown)
            os.lseek(self.fd, 0, os.SEEK_SET)
            try:
                with open(self.fd, "rb", closefd=False) as reader:
                    contents = _parse(reader, shown, "--out")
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
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(
                "--out", f"{shown!r} is being written by another sweep (it is locked)"
            ) from None
        except OSError:
            return  # a file system without locks

    def _cut(self, size: int) -> None:
        try:
            os.ftruncate(self.fd, size)
            os.fsync(self.fd)
        except OSError as err:
            raise WriteError("--out", self.path, err.strerror or str(err)) from None

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` as one line (unbuffered, then fsynced); on a failed write
        (:class:`~apf_mujoco.output.WriteError`) the file is cut back to its last
        complete line."""
        line = (json.dumps(_json_safe(row), separators=(",", ":"), allow_nan=False) + "\n").encode()
        with signals_deferred():
            try:
                _write_all(self.fd, line)
                os.fsync(self.fd)
            except OSError as err:
                with contextlib.suppress(OSError):  # shrinking a file needs no room
                    os.ftruncate(self.fd, self.size)
                raise WriteError("--out", self.path, err.strerror or str(err)) from None
            self.size += len(line)
            self.written += 1
        self.rows[key_of(row)] = dict(row)

    def close(self) -> None:
        """Close (and unlock) the file; a file this sweep made but never wrote is removed.
        (Every line was fsynced when written, so closing cannot lose one.)"""
        fd, self.fd = self.fd, None
        if fd is None:
            return
        empty = not self.existed and getattr(self, "size", 0) == 0
        with contextlib.suppress(OSError):
            os.close(fd)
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
    A file that is not a regular file (a FIFO, a device, a folder), a line that
    is no sweep row, and rows of one mode with different settings are a
    :class:`SweepError` (``option``) naming the file.
    """
    rows: dict[WorldKey, dict[str, Any]] = {}
    notes: list[str] = []
    duplicates = 0
    for p in paths:
        shown = str(p)
        fd = _open_regular(p, os.O_RDONLY, shown, option)
        try:
            with open(fd, "rb", closefd=False) as stream:
                contents = _parse(stream, shown, option)
        except OSError as err:
            raise SweepError(option, f"{shown!r}: cannot read: {err.strerror or err}") from None
        finally:
            os.close(fd)
        if contents.tail_bytes:
            notes.append(f"{shown}: an incomplete last line ({contents.tail_bytes} bytes) left out")
        duplicates += contents.duplicates
        for key, row in contents.rows.items():
            if key in rows:
                duplicates += 1
                continue
            rows[key] = row
    _check_same_settings(rows.values(), option)
    if duplicates:
        notes.append(f"{duplicates} repeated world(s) left out (the first row of each kept)")
    return list(rows.values()), notes
