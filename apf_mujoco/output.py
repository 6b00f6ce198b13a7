"""Writing results safely: checked up front, written to a temporary file, renamed when complete.

Nothing is ever left half-written: a crash or an error mid-way leaves either
the old file or none. The checks here run before any work, so a command with a
bad output path, format or size fails at once with one message:

* :func:`output_format` -- the file's extension names a format we can write
  (:data:`PLOT_FORMATS`, :data:`VIDEO_FORMATS`, :data:`JSON_FORMATS`);
* :func:`check_frame_size` and :func:`check_fps` -- video settings within
  :data:`VIDEO_SIDE` and :data:`VIDEO_FPS`;
* :func:`check_writable` -- a file can be created there;
* :func:`check_distinct` -- no output is an input, nor another output.

Symbolic links: an output path that is a symlink is written *through* (its
target is replaced and the link kept), and two paths count as the same file
when they resolve to the same file.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

__all__ = [
    "JSON_FORMATS",
    "PLOT_FORMATS",
    "VIDEO_FORMATS",
    "VIDEO_FPS",
    "VIDEO_SIDE",
    "AtomicFile",
    "OutputError",
    "atomic_path",
    "check_distinct",
    "check_fps",
    "check_frame_size",
    "check_writable",
    "output_format",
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

    A symlink is checked (and later written) through to its target.
    """
    p = Path(path)
    target = _resolved(p)
    if target.is_dir():
        raise OutputError(f"{what} path {str(p)!r} is a directory; give a file name")
    if target.exists() and not target.is_file():
        raise OutputError(f"{what} path {str(p)!r} is not a regular file")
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
    return p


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


class AtomicFile:
    """A temporary file beside ``path``: :meth:`commit` renames it onto ``path``,
    :meth:`discard` deletes it. Checked for writability when made.

    A ``path`` that is a symbolic link is written through: the temporary file
    lies beside the link's target, which it replaces; the link stays.
    """

    def __init__(self, path: str | os.PathLike, what: str = "output") -> None:
        p = check_writable(path, what)
        target = _resolved(p)
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(
                prefix=f".{target.name}.", suffix=target.suffix or ".tmp", dir=target.parent
            )
        except OSError as e:
            raise OutputError(f"{what} path {str(p)!r} is not writable: {e.strerror}") from None
        os.close(fd)
        self.path = p
        self.target = target
        self.tmp = Path(tmp)

    def commit(self) -> Path:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are for sharing
        os.replace(self.tmp, self.target)
        return self.path

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success."""
    f = AtomicFile(path, what)
    try:
        yield f.tmp
        f.commit()
    except BaseException:
        f.discard()
        raise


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
