"""Writing results safely: checked up front, written to a temporary file, renamed when complete.

Nothing is ever left half-written: a crash or an error mid-way leaves either
the old file or none. The checks here run before any work, so a command with a
bad output path, format or size fails at once with one message:

* :func:`output_format` -- the file's extension names a format we can write
  (:data:`PLOT_FORMATS`, :data:`VIDEO_FORMATS`, :data:`JSON_FORMATS`,
  :data:`PATH_FORMATS`);
* :func:`check_frame_size` and :func:`check_fps` -- video settings within
  :data:`VIDEO_SIDE` and :data:`VIDEO_FPS`;
* :func:`check_writable` -- a file can be created there (a path ending in ``/``
  names a folder and is refused);
* :func:`check_distinct` -- no output is an input, nor another output;
* :func:`safe_name` -- a case name made safe to put into a file name.

Symbolic links: an output path that is a symlink is written *through* (its
target is replaced and the link kept), and two paths count as the same file
when they resolve to the same file. A FIFO, a device or a directory is never
an output (:class:`OutputError`).

Failures while writing (a full disk, say) are a :class:`WriteError` naming the
output and the reason; the temporary file is removed and the old file kept.
:func:`staged` defers every commit to its end, so a command writing several
files writes all of them or none. A file that replaces another keeps its
permissions; a new one gets those the umask allows.

:func:`signals_raise` turns SIGTERM, SIGHUP and SIGINT into :class:`Interrupted`
(exit status ``128 + signal``), and every temporary file or folder still pending
is removed (:func:`remove_temps`). The rule: a signal that arrives before the
outputs are committed (:func:`mark_committed`) interrupts the command, whatever
code runs when it arrives, and nothing is committed after it; one that arrives
later is ignored -- the outputs are complete and the command ends with its own
status.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
import types
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "JSON_FORMATS",
    "PATH_FORMATS",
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
    "interruption_reported",
    "json_text",
    "mark_committed",
    "output_format",
    "raise_if_interrupted",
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
#: Path-file extensions (``--path-out``): a ROS ``nav_msgs/Path`` as YAML, or CSV.
PATH_FORMATS: dict[str, str] = {".yaml": "yaml", ".yml": "yaml", ".csv": "csv"}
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


class _SignalState:
    """What the :func:`signals_raise` blocks (shared by nested ones) know of their signal."""

    def __init__(self) -> None:
        self.depth = 0  # nesting of signals_raise blocks
        self.defer = 0  # nesting of signals_deferred blocks
        self.received: int | None = None  # the first signal of the outermost block
        self.committed = False  # the outputs are in place (mark_committed)
        self.handed = False  # an Interrupted left a block: its caller reports it

    def pending(self) -> bool:
        """A signal arrived before the commit and is not yet handed to a caller:
        the command is to end as interrupted."""
        return (
            bool(self.depth) and self.received is not None and not (self.committed or self.handed)
        )


_SIGNAL = _SignalState()

#: Modules whose Python functions compiled code calls back (numba's unpickling of
#: constants): an exception raised there comes out of the compiled call as a
#: ``SystemError`` (or is lost), so the handler lets the callback return first.
_CALLBACK_MODULES = ("numba.core.serialize",)


def _in_callback(frame: types.FrameType | None) -> bool:
    """Whether ``frame`` runs (or is called by) one of :data:`_CALLBACK_MODULES`."""
    while frame is not None:
        name = frame.f_globals.get("__name__")
        if isinstance(name, str) and name.startswith(_CALLBACK_MODULES):
            return True
        frame = frame.f_back
    return False


def raise_if_interrupted() -> None:
    """:class:`Interrupted` when a signal arrived (before the commit) in the current
    :func:`signals_raise` block, even if the :class:`Interrupted` first raised for it
    was lost on the way (swallowed by a library, turned into another error).

    Called where work goes on (a frame added, an output opened or committed), never
    in cleanup."""
    if _SIGNAL.pending():
        raise Interrupted(_SIGNAL.received)  # type: ignore[arg-type]


def interruption_reported(status: int) -> None:
    """A command returned ``status`` from a :func:`signals_raise` block: when that is
    ``128 +`` the signal received, it has reported the interruption itself (its own
    message), and the block's end does not raise it again."""
    if _SIGNAL.pending() and status == 128 + _SIGNAL.received:  # type: ignore[operator]
        _SIGNAL.handed = True


def mark_committed() -> None:
    """The command's outputs are in place: a signal from now on no longer interrupts it.

    It is noted and ignored, and the command ends with its own exit status (its
    outputs are complete). :func:`staged` (at the end of the outermost block) and
    :class:`AtomicFile` (a file committed outside one, not inside a temporary
    folder) call it; outside a :func:`signals_raise` block it does nothing."""
    if _SIGNAL.depth:
        _SIGNAL.committed = True


def _interrupted_cause(err: BaseException) -> Interrupted | None:
    """The :class:`Interrupted` that ``err`` is, or that caused it (``__cause__`` or
    ``__context__``, e.g. a ``SystemError`` of compiled code), if any."""
    seen: set[int] = set()
    e: BaseException | None = err
    while e is not None and id(e) not in seen:
        if isinstance(e, Interrupted):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


@contextlib.contextmanager
def signals_raise(
    signums: tuple[int, ...] = SIGNALS, *, until_exit: bool = False
) -> Iterator[None]:
    """Within the block, the first of ``signums`` raises :class:`Interrupted`.

    Every ``with`` and ``finally`` then cleans up as for any error (temporary
    files removed, worker processes and ffmpeg ended); later signals are ignored
    so that this cleanup is never cut short. Leaving the block by
    :class:`Interrupted` also removes whatever temporary file is still pending.
    A signal ignored when the block starts (``nohup``) stays ignored. Outside
    the main thread this does nothing.

    The rule: a signal that arrives before the outputs are committed
    (:func:`mark_committed`) ends the block with :class:`Interrupted`, whatever
    runs when it arrives -- Python code, compiled code (its callbacks are let
    return first), a library that turns the exception into another error (any
    error leaving the block then is the :class:`Interrupted`) or swallows it (it is
    raised again at the next :func:`raise_if_interrupted`, commit or
    :func:`signals_deferred`, at the latest when the block ends); no output is
    committed after it. A signal after the commit is ignored: the block ends as
    it would have. ``until_exit`` (the program's own ``main``): the signals stay
    ignored after the block, until the process exits.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    state = _SIGNAL
    outermost = state.depth == 0
    if outermost:
        state.received, state.committed, state.handed, state.defer = None, False, False, 0
    previous: dict[int, object] = {}

    def handler(signum: int, frame: object) -> None:
        if state.received is None and _in_callback(frame):
            _again_soon(signum, handler)  # once the callback has returned
            return
        for s in previous:
            signal.signal(s, signal.SIG_IGN)
        if state.received is not None:  # only the first one acts
            return
        state.received = signum
        if state.committed or state.defer:  # ignored, or raised when the deferral ends
            return
        raise Interrupted(signum)

    for s in signums:
        current = signal.getsignal(s)
        if current is signal.SIG_IGN:
            continue
        previous[s] = current
        signal.signal(s, handler)
    hook = sys.unraisablehook
    if outermost:  # no report of what a signal breaks in a finaliser (see _unraisable)
        sys.unraisablehook = functools.partial(_unraisable, hook)
    state.depth += 1
    try:
        yield
        raise_if_interrupted()  # one that was swallowed on the way
    except BaseException as err:
        cause = _interrupted_cause(err)
        if cause is None and not state.pending():
            raise
        remove_temps()
        state.handed = True  # the caller reports it (an outer block does not again)
        if cause is err:
            raise
        # e.g. a SystemError out of compiled code, a ctypes.ArgumentError
        raise Interrupted(cause.signum if cause else state.received) from err  # type: ignore[arg-type]
    finally:
        state.depth -= 1
        if outermost and not until_exit:
            sys.unraisablehook = hook
        if until_exit:
            state.committed = True  # the outcome is decided: what is left is the exit
        for s, h in previous.items():
            keep = signal.SIG_IGN if until_exit else h if h is not None else signal.SIG_DFL
            signal.signal(s, keep)


#: Seconds after which a signal that arrived in a callback of compiled code comes again.
_AGAIN_S = 0.002


def _again_soon(signum: int, handler: Callable[[int, Any], None]) -> None:
    """Send ``signum`` again in :data:`_AGAIN_S` (from a thread: a signal raised in
    its own handler would run it again at once, inside), if ``handler`` still
    handles it then."""

    def again() -> None:
        if signal.getsignal(signum) is handler:
            signal.raise_signal(signum)

    timer = threading.Timer(_AGAIN_S, again)
    timer.daemon = True
    timer.start()


def _unraisable(hook: Callable[[Any], object], unraisable: Any) -> None:
    """``sys.unraisablehook`` in a :func:`signals_raise` block (and, ``until_exit``,
    until the process exits): an :class:`Interrupted` raised in a finaliser is not
    reported (it is raised again, see there), nor, once a signal has arrived,
    anything a finaliser then fails at -- the objects the interruption left half
    made (``Exception ignored in: ... __del__``) -- the interruption's one line is
    the report."""
    if _SIGNAL.received is not None or isinstance(
        getattr(unraisable, "exc_value", None), Interrupted
    ):
        return
    hook(unraisable)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold an interruption back until the block ends.

    For the few steps that make something :func:`remove_temps` or a ``with``
    must know of -- a temporary file and its registration, a child process and
    its handle -- so that :class:`Interrupted` cannot be raised between the two
    and leave the file or the process behind. (Blocking the signal itself would
    not do: Python runs its handler at a later bytecode, possibly inside.)
    The block's end raises :class:`Interrupted` when a signal arrived before the
    commit (in it or earlier, lost on the way), so it is for work, never cleanup."""
    _SIGNAL.defer += 1
    try:
        yield
    finally:
        _SIGNAL.defer -= 1
        if _SIGNAL.defer == 0:
            raise_if_interrupted()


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
    """The format ``path``'s extension names (case-insensitive), or :class:`OutputError`
    (also for a path that names a folder: ``r.json/``)."""
    _refuse_folder_name(os.fsdecode(path), what)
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
    text = os.fsdecode(path)
    if not text:
        raise OutputError(f"{what}: empty path")
    _refuse_folder_name(text, what)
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


def _refuse_folder_name(text: str, what: str) -> None:
    ending = _folder_ending(text)
    if ending:
        raise OutputError(
            f"{what} path {text!r} ends in {ending!r}, so it names a folder; give a file name"
        )


def _folder_ending(text: str) -> str:
    """How ``text`` ends when that makes it a folder's name: ``/``, ``/.`` or ``/..``
    (pathlib drops a trailing ``/`` or ``/.``, and so would write a file); else
    ``""``. (A bare ``.`` or ``..`` is the folder itself, refused as one.)"""
    flat = text.replace(os.altsep, os.sep) if os.altsep else text
    if flat.endswith(os.sep):
        return text[-1]
    head, sep, last = flat.rpartition(os.sep)
    return f"{text[len(head)]}{last}" if sep and last in (".", "..") else ""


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
        self.renamed = False

    def commit(self) -> Path:
        """Rename the finished file onto ``path`` (at the end of a :func:`staged` block).

        Not after a signal (:class:`Interrupted` instead, the file discarded); a
        file renamed into place (not inside a temporary folder) is the command's
        output: :func:`mark_committed`."""
        if _STAGE is not None:
            if not self.done:
                self.done = True
                _STAGE.append(self)
            return self.path
        try:
            with signals_deferred():  # renamed and marked before a signal can act
                raise_if_interrupted()
                self._rename()
                if not _in_temp_folder(self.target):
                    mark_committed()
        except BaseException:
            self.discard()
            raise
        return self.path

    def _rename(self) -> Path:
        try:
            # mkstemp makes 0600: a new output gets the umask's mode, a replaced one its own
            os.chmod(self.tmp, _mode_for(self.target))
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
        self.done = self.renamed = True
        return self.path

    def discard(self) -> None:
        """Delete the temporary file (nothing once it has been renamed into place)."""
        if self.renamed:
            return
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


def _mode_for(target: Path) -> int:
    """The permissions of a file written onto ``target``: those of the file it
    replaces (read, write, execute bits), else what the umask leaves of 0666."""
    try:
        return stat.S_IMODE(os.stat(target).st_mode) & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _in_temp_folder(path: Path) -> bool:
    """Whether ``path`` lies in a temporary folder still pending (a folder output
    being written, renamed into place whole later)."""
    with _PENDING_LOCK:
        folders = [_resolved(p) for p, folder in _PENDING.items() if folder]
    return any(f in path.parents for f in folders)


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
    so far, the old files are kept. A signal that arrived in the block (even one
    whose :class:`Interrupted` was lost) means no rename; the renames themselves
    run before a signal can act, and the outermost block's end is the command's
    commit (:func:`mark_committed`).
    """
    global _STAGE
    outer, _STAGE = _STAGE, []
    files = _STAGE
    try:
        yield files
        _STAGE = outer
        with signals_deferred():  # all renamed (and marked) before a signal can act
            raise_if_interrupted()  # one that arrived in the block: nothing is renamed
            for f in files:
                f._rename()
            if outer is None:
                mark_committed()
    except BaseException:
        _STAGE = outer
        for f in reversed(files):
            f.discard()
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


def json_text(data: object) -> str:
    """``data`` as JSON text, NaN and inf as ``null``: an object one member a
    line (indented by one space a level), a list holding objects or lists one
    item a line (a path one point a line), any other list on one line.

    The same value as ``json.dumps(data, indent=1)`` after the NaN clean-up,
    made by the C encoder a line or a path at a time: the pure-Python encoder
    that any ``indent`` selects took about 4 ms a case on the paths of a
    ``plan --json``, more than the plans of ``paper_like`` themselves."""
    out: list[str] = []
    _encode(data, 0, out)
    return "".join(out)


_ENCODER = json.JSONEncoder(allow_nan=False)  # (no indent: the C encoder)


def _encode(obj: object, level: int, out: list[str]) -> None:
    pad = "\n" + " " * (level + 1)
    if isinstance(obj, dict) and obj:
        out.append("{")
        for n, (k, v) in enumerate(obj.items()):
            out.append(pad if n == 0 else "," + pad)
            out.append(_ENCODER.encode(_key(k)) + ": ")
            _encode(v, level + 1, out)
        out.append("\n" + " " * level + "}")
    elif (
        isinstance(obj, (list, tuple))
        and obj
        and isinstance(obj[0], (list, tuple))
        and (points := _points_text(obj))
    ):
        out.append("[" + pad + points[1:-1].replace("], [", "]," + pad + "[") + "\n")
        out.append(" " * level + "]")
    elif isinstance(obj, (list, tuple)) and any(isinstance(v, (dict, list, tuple)) for v in obj):
        out.append("[")
        for n, v in enumerate(obj):
            out.append(pad if n == 0 else "," + pad)
            _encode(v, level + 1, out)
        out.append("\n" + " " * level + "]")
    else:
        out.append(_leaf(obj))


def _points_text(obj: list | tuple) -> str:
    """``obj`` on one line if it is a list of flat lists of numbers (a path),
    else ``""``: told from its text (one C call, no Python loop over the
    points) -- no string, no object, one ``[`` a item, and every item a list
    (``"[["`` first, ``"]]"`` last and ``"], ["`` between each two)."""
    text = _leaf(obj)
    n = len(obj)
    if (
        '"' not in text
        and "{" not in text
        and text.startswith("[[")
        and text.endswith("]]")
        and text.count("[") == n + 1
        and text.count("], [") == n - 1
    ):
        return text
    return ""


def _leaf(obj: object) -> str:
    try:
        return _ENCODER.encode(obj)
    except ValueError:  # a NaN or inf in it (a value: null; a key: "NaN", as json writes keys)
        return json.dumps(_clean(obj))


def _key(k: object) -> str:
    """An object's key as JSON writes it (a string; numbers, booleans and None
    as their JSON text), else the ``TypeError`` ``json.dumps`` raises."""
    if isinstance(k, str):
        return k
    if k is None or isinstance(k, (bool, int, float)):
        return json.dumps(k)
    raise TypeError(f"keys must be str, int, float, bool or None, not {type(k).__name__}")


def write_json(path: str | os.PathLike, data: object, what: str = "JSON") -> Path:
    """Write ``data`` as JSON (:func:`json_text`), atomically."""
    with atomic_path(path, what) as tmp:
        tmp.write_text(json_text(data) + "\n")
    return Path(path)
