"""Writing results safely: checked up front, written to a temporary file, renamed when complete.

Nothing is ever left half-written: a crash or an error mid-way leaves either
the old file or none. The checks here run before any work, so a command with a
bad output path, format or size fails at once with one message:

* :func:`output_format` -- the file's extension names a format we can write
  (:data:`PLOT_FORMATS`, :data:`VIDEO_FORMATS`, :data:`JSON_FORMATS`);
* :func:`check_frame_size` and :func:`check_fps` -- video settings within
  :data:`VIDEO_SIDE` and :data:`VIDEO_FPS`;
* :func:`check_writable` -- a file can be created there;
* :func:`check_distinct` -- no output is an input, nor another output;
* :func:`safe_name` -- a case name made safe to put into a file name.

Symbolic links: an output path that is a symlink is written *through* (its
target is replaced and the link kept), and two paths count as the same file
when they resolve to the same file. A FIFO, a device or a directory is never
an output (:class:`OutputError`).

Failures while writing (a full disk, say) are a :class:`WriteError` naming the
output and the reason; the temporary file is removed and the old file kept.
:func:`staged` defers every commit to its end, so a command writing several
files writes all of them or none. :func:`signals_raise` turns SIGTERM, SIGHUP
and SIGINT into :class:`Interrupted` (exit status ``128 + signal``), and every
temporary file or folder still pending is removed (:func:`remove_temps`).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

__all__ = [
    "JSON_FORMATS",
    "PLOT_FORMATS",
    "VIDEO_FORMATS",
    "VIDEO_FPS",
    "VIDEO_SIDE",
    "AtomicFile",
    "Interrupted",
    "OutputError",
    "WriteError",
    "atomic_path",
    "check_distinct",
    "check_fps",
    "check_frame_size",
    "check_writable",
    "output_format",
    "register_temp",
    "remove_temps",
    "safe_name",
    "signals_deferred",
    "signals_raise",
    "staged",
    "temp_stem",
    "write_json",
]

#: Figure extensions -> matplotlib format (``--plot``; the extension decides the format).
PLOT_FORMATS: dict[str, str] = {
    ".png": "png",
    ".jpg": "jpeg",
    ".jpeg": "jpeg",
    ".pdf": "pdf",
    ".svg": "svg",
}
#: Video extensions -> container (H.264, yuv420p, through imageio-ffmpeg).
VIDEO_FORMATS: dict[str, str] = {".mp4": "mp4"}
#: Result-file extensions.
JSON_FORMATS: dict[str, str] = {".json": "json"}
#: Smallest and largest video width or height in pixels. Both must be even: H.264 in
#: yuv420p stores colour per 2x2 pixels. The encoder pads to its 16-pixel macro-blocks
#: itself (and crops on playback), so no size is ever rescaled.
VIDEO_SIDE: tuple[int, int] = (16, 4096)
#: Smallest and largest video frame rate (frames per second of simulated time).
VIDEO_FPS: tuple[int, int] = (1, 240)


class OutputError(ValueError):
    """An output path or setting that cannot be written; the message says which and why."""


class WriteError(OutputError):
    """Writing an output failed (e.g. the disk is full); ``path`` and ``reason`` say which, why."""

    def __init__(self, what: str, path: str | os.PathLike, reason: str) -> None:
        self.what, self.path, self.reason = what, str(path), reason
        super().__init__(f"{what} path {self.path!r}: cannot write: {reason}")


def _reason(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP arrived (see :func:`signals_raise`); exit with :attr:`status`."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        try:
            self.name = signal.Signals(signum).name
        except ValueError:
            self.name = f"signal {signum}"
        super().__init__(self.name)

    @property
    def status(self) -> int:
        """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


# ---------------------------------------------------------------- temporary files

#: Temporary files and folders not yet committed or removed (path -> is a folder).
_PENDING: dict[Path, bool] = {}
_PENDING_LOCK = threading.Lock()


def register_temp(path: str | os.PathLike, *, folder: bool = False) -> None:
    """Remember a temporary file (or folder) so that :func:`remove_temps` can remove it."""
    with _PENDING_LOCK:
        _PENDING[Path(path)] = folder


def forget_temp(path: str | os.PathLike) -> None:
    """``path`` was committed or removed: no longer pending."""
    with _PENDING_LOCK:
        _PENDING.pop(Path(path), None)


def remove_temps() -> None:
    """Remove every temporary file and folder still pending (after an interruption)."""
    with _PENDING_LOCK:
        pending = list(_PENDING.items())
        _PENDING.clear()
    for path, folder in reversed(pending):
        if folder:
            shutil.rmtree(path, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                path.unlink()


#: The signals :func:`signals_raise` turns into :class:`Interrupted` (those this OS has).
SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


@contextlib.contextmanager
def signals_raise(signums: tuple[int, ...] = SIGNALS) -> Iterator[None]:
    """Within the block, the first of ``signums`` raises :class:`Interrupted`.

    Every ``with`` and ``finally`` then cleans up as for any error (temporary
    files removed, worker processes and ffmpeg ended); later signals are ignored
    so that this cleanup is never cut short. Leaving the block by
    :class:`Interrupted` also removes whatever temporary file is still pending.
    A signal ignored when the block starts (``nohup``) stays ignored. Outside
    the main thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous: dict[int, object] = {}

    def handler(signum: int, frame: object) -> None:
        for s in previous:
            signal.signal(s, signal.SIG_IGN)
        if _DEFER_DEPTH:  # inside signals_deferred(): raised when it ends
            _DEFERRED.append(signum)
            return
        raise Interrupted(signum)

    for s in signums:
        current = signal.getsignal(s)
        if current is signal.SIG_IGN:
            continue
        previous[s] = current
        signal.signal(s, handler)
    try:
        yield
    except Interrupted:
        remove_temps()
        raise
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


#: Depth of :func:`signals_deferred` blocks, and the signal that arrived in one.
_DEFER_DEPTH = 0
_DEFERRED: list[int] = []


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold an interruption back until the block ends.

    For the few steps that make something :func:`remove_temps` or a ``with``
    must know of -- a temporary file and its registration, a child process and
    its handle -- so that :class:`Interrupted` cannot be raised between the two
    and leave the file or the process behind. (Blocking the signal itself would
    not do: Python runs its handler at a later bytecode, possibly inside.)"""
    global _DEFER_DEPTH
    _DEFER_DEPTH += 1
    try:
        yield
    finally:
        _DEFER_DEPTH -= 1
        if _DEFER_DEPTH == 0 and _DEFERRED:
            signum = _DEFERRED[0]
            _DEFERRED.clear()
            raise Interrupted(signum)


_SAFE = re.compile(r"[^A-Za-z0-9._-]")


def safe_name(name: str) -> str:
    """``name`` as one safe file-name part: every character outside ``[A-Za-z0-9._-]``
    and every leading dot become ``_`` (so ``../x`` is ``___x``; never empty)."""
    text = _SAFE.sub("_", str(name))
    stripped = text.lstrip(".")
    return "_" * (len(text) - len(stripped)) + stripped or "_"


def _names(formats: Mapping[str, str]) -> str:
    return ", ".join(formats)


def output_format(path: str | os.PathLike, formats: Mapping[str, str], what: str) -> str:
    """The format ``path``'s extension names (case-insensitive), or :class:`OutputError`."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in formats:
        return formats[suffix]
    why = f"has the unsupported extension {p.suffix!r}" if suffix else "has no file extension"
    raise OutputError(f"{what} path {str(p)!r} {why}; use one of {_names(formats)}")


def check_frame_size(width: int, height: int, what: str = "video") -> None:
    """:class:`OutputError` unless both sides are even and within :data:`VIDEO_SIDE`."""
    lo, hi = VIDEO_SIDE
    for name, v in (("width", width), ("height", height)):
        if not (isinstance(v, int) and lo <= v <= hi and v % 2 == 0):
            raise OutputError(f"{what} {name} {v!r} is not an even number of pixels in {lo}..{hi}")


def check_fps(fps: int, what: str = "video") -> None:
    """:class:`OutputError` unless ``fps`` is a whole number within :data:`VIDEO_FPS`."""
    lo, hi = VIDEO_FPS
    if not (isinstance(fps, int) and lo <= fps <= hi):
        raise OutputError(f"{what} frame rate {fps!r} is not a whole number in {lo}..{hi}")


def _resolved(path: str | os.PathLike) -> Path:
    """``path`` made absolute with every symbolic link resolved (it need not exist)."""
    return Path(os.path.realpath(os.path.abspath(path)))


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """Fail early (before any work) if ``path`` cannot be written; return ``path``.

    A symlink is checked (and later written) through to its target, but the
    folders of a link's target are never made: a link (the path itself or a
    folder on it) into a folder that does not exist is an :class:`OutputError`.
    An empty path, and any :class:`OSError` while looking (a name too long, say),
    is an :class:`OutputError` naming ``what`` and the reason.
    """
    if not os.fspath(path):
        raise OutputError(f"{what}: empty path")
    p = Path(path)
    try:
        _check_writable(p, what)
    except OSError as e:
        raise OutputError(f"{what} path {str(p)!r}: {_reason(e)}") from None
    except ValueError as e:  # a NUL in the name
        if isinstance(e, OutputError):
            raise
        raise OutputError(f"{what} path {str(p)!r}: not a valid file name ({e})") from None
    return p


def _check_writable(p: Path, what: str) -> None:
    target = _resolved(p)
    if target.is_symlink():  # realpath stopped at a loop
        raise OutputError(f"{what} path {str(p)!r} is a loop of symbolic links")
    _check_links(p, target, what)
    if target.is_dir():
        raise OutputError(f"{what} path {str(p)!r} is a directory; give a file name")
    if target.exists() and not target.is_file():
        kind = _kind(target)
        raise OutputError(f"{what} path {str(p)!r} is {kind}, not a regular file; give a file name")
    probe = target.parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"{what} path {str(p)!r}: {str(probe)!r} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK) or (
        target.exists() and not os.access(target, os.W_OK)
    ):
        raise OutputError(f"{what} path {str(p)!r} is not writable")
    try:  # the real test: can a file be created there?
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as e:
        raise OutputError(f"{what} path {str(p)!r} is not writable: {e.strerror}") from None


def _check_links(p: Path, target: Path, what: str) -> None:
    """No folder is ever made at the far end of a symbolic link: refuse ``p`` when it
    is a link whose target's folder is missing, or when a folder on its way is a
    link to nowhere."""
    given = Path(os.path.abspath(p))
    if given.is_symlink() and not target.parent.exists():
        raise OutputError(
            f"{what} path {str(p)!r} is a symbolic link to {str(target)!r}, whose folder "
            "does not exist (the folders of a link's target are never made)"
        )
    for folder in given.parents:
        if os.path.lexists(folder):
            if folder.is_symlink() and not folder.exists():
                raise OutputError(
                    f"{what} path {str(p)!r}: its folder {str(folder)!r} is a symbolic link "
                    f"to the missing {os.readlink(folder)!r} (the folders of a link's "
                    "target are never made)"
                )
            return


def _kind(path: Path) -> str:
    mode = path.stat().st_mode
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def _same_file(a: Path, b: Path) -> bool:
    """Both resolve to one path, or both exist and are one file (hard links)."""
    if a == b:
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_distinct(
    outputs: Iterable[tuple[str, str | os.PathLike]],
    inputs: Iterable[tuple[str, str | os.PathLike]] = (),
) -> None:
    """:class:`OutputError` if an output is an input or another output.

    ``outputs`` and ``inputs`` are ``(what, path)`` pairs, ``what`` naming the
    option in the message (``"--json"``). Paths are compared resolved.
    """
    seen_in = [(what, p, _resolved(p)) for what, p in inputs]
    seen_out: list[tuple[str, str | os.PathLike, Path]] = []
    for what, p in outputs:
        r = _resolved(p)
        for other, q, rq in seen_in:
            if _same_file(r, rq):
                raise OutputError(
                    f"{what} path {str(p)!r} is the {other} {str(q)!r}; "
                    "an output must not replace an input"
                )
        for other, q, rq in seen_out:
            if _same_file(r, rq):
                same = "" if str(p) == str(q) else f" ({str(q)!r})"
                raise OutputError(
                    f"{what} path {str(p)!r} is also the {other} path{same}; "
                    "give each output its own file"
                )
        seen_out.append((what, p, r))


#: The commits deferred by the innermost :func:`staged` block (None: commit at once).
_STAGE: list[AtomicFile] | None = None


class AtomicFile:
    """A temporary file beside ``path``: :meth:`commit` renames it onto ``path``,
    :meth:`discard` deletes it. Checked for writability when made.

    A ``path`` that is a symbolic link is written through: the temporary file
    lies beside the link's target, which it replaces; the link stays. Folders
    made for it are removed again by :meth:`discard` (when empty). Inside a
    :func:`staged` block, :meth:`commit` only marks the file done; the block's
    end renames it.
    """

    def __init__(self, path: str | os.PathLike, what: str = "output") -> None:
        p = check_writable(path, what)
        target = _resolved(p)
        made = [d for d in (target.parent, *target.parent.parents) if not d.exists()]
        with signals_deferred():  # the file is registered before a signal can act
            try:
                target.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(
                    prefix=f".{temp_stem(target.name)}.",
                    suffix=_temp_suffix(target),
                    dir=target.parent,
                )
            except OSError as e:
                _rmdirs(made)
                raise WriteError(what, p, _reason(e)) from None
            register_temp(tmp)
        os.close(fd)
        self.path = p
        self.what = what
        self.target = target
        self.tmp = Path(tmp)
        self._made = made
        self.done = False

    def commit(self) -> Path:
        """Rename the finished file onto ``path`` (at the end of a :func:`staged` block)."""
        if _STAGE is not None:
            if not self.done:
                self.done = True
                _STAGE.append(self)
            return self.path
        return self._rename()

    def _rename(self) -> Path:
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are for sharing
            fd = os.open(self.tmp, os.O_RDONLY)
            try:
                os.fsync(fd)  # a full disk may only show here
            finally:
                os.close(fd)
            os.replace(self.tmp, self.target)
        except OSError as e:
            self.discard()
            raise WriteError(self.what, self.path, _reason(e)) from None
        forget_temp(self.tmp)
        self.done = True
        return self.path

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)
        forget_temp(self.tmp)
        _rmdirs(self._made)
        self._made = []


#: Longest part of an output's name in the name of its temporary file or folder
#: (a name near the file system's limit of 255 must leave room for the rest).
TEMP_STEM = 40


def temp_stem(name: str) -> str:
    """``name`` cut to :data:`TEMP_STEM` characters, to begin a temporary file's name."""
    return name[:TEMP_STEM]


def _temp_suffix(target: Path) -> str:
    """The output's extension (some writers pick the format by it), when short."""
    suffix = target.suffix
    return suffix if suffix and len(suffix) <= 16 else ".tmp"


def _rmdirs(folders: list[Path]) -> None:
    """Remove the folders made for an output (deepest first), those still empty."""
    for d in folders:
        try:
            d.rmdir()
        except OSError:
            return


@contextlib.contextmanager
def staged() -> Iterator[list[AtomicFile]]:
    """Defer the renames of every :class:`AtomicFile` committed in the block to its end.

    A command that writes several outputs thus writes all of them or none: an
    error (or an :class:`Interrupted`) in the block discards every file written
    so far, the old files are kept.
    """
    global _STAGE
    outer, _STAGE = _STAGE, []
    files = _STAGE
    try:
        yield files
    except BaseException:
        _STAGE = outer
        for f in reversed(files):
            f.discard()
        raise
    _STAGE = outer
    for i, f in enumerate(files):
        try:
            f._rename()
        except BaseException:
            for g in reversed(files[i + 1 :]):
                g.discard()
            raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    An :class:`OSError` while writing (a full disk) becomes a :class:`WriteError`.
    """
    f = AtomicFile(path, what)
    try:
        yield f.tmp
    except OSError as e:
        f.discard()
        raise WriteError(what, path, _reason(e)) from None
    except BaseException:
        f.discard()
        raise
    f.commit()


def _clean(obj):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def write_json(path: str | os.PathLike, data: object, what: str = "JSON") -> Path:
    """Write ``data`` as JSON, atomically."""
    with atomic_path(path, what) as tmp:
        tmp.write_text(json.dumps(_clean(data), indent=1) + "\n")
    return Path(path)
