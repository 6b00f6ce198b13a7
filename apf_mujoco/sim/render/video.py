"""MP4 files from frames: :class:`VideoWriter` streams them (H.264, yuv420p)
through imageio-ffmpeg (which ships its own ffmpeg; the ``video`` extra) into a
temporary file renamed when complete, so a failed render never leaves half a
video; ffmpeg's exit status is checked, so a video it could not finish (a full
disk) is an error, never a file. Frame rates lie within
:data:`apf_mujoco.output.VIDEO_FPS` (1..240).
"""

from __future__ import annotations

import collections
import contextlib
import errno
import os
import re
import subprocess
import threading
from pathlib import Path

import numpy as np

from apf_mujoco.extras import require
from apf_mujoco.output import (
    VIDEO_FORMATS,
    AtomicFile,
    WriteError,
    check_fps,
    check_frame_size,
    output_format,
    raise_if_interrupted,
    signals_deferred,
)
from apf_mujoco.sim.render.errors import RenderError

#: The system errors looked for in ffmpeg's messages, most telling first.
_SYSTEM_ERRORS = tuple(
    os.strerror(getattr(errno, name))
    for name in ("ENOSPC", "EDQUOT", "EFBIG", "EROFS", "EACCES", "EIO")
    if hasattr(errno, name)
)
#: ffmpeg's constant rate factor for libx264 (lower is better; 15: visually lossless).
CRF = 15


class VideoWriter:
    """MP4 writer (H.264, yuv420p, through the ffmpeg of imageio-ffmpeg) into a temp
    file, renamed on :meth:`close`.

    The frame size is taken from the first frame (even sides within
    :data:`~apf_mujoco.output.VIDEO_SIDE`); every later frame must have it too.
    ffmpeg runs in a session of its own (a Ctrl-C in the terminal reaches only
    us; we end it), started and registered before a signal can act
    (:func:`~apf_mujoco.output.signals_deferred`), and its exit status is
    checked: a video ffmpeg could not finish (a full disk: "Error writing
    trailer") is a :class:`~apf_mujoco.output.WriteError` and never replaces
    ``path``.
    """

    def __init__(self, path: str | os.PathLike, fps: int = 30) -> None:
        self._ffmpeg = require("imageio_ffmpeg", "video", "--video")
        output_format(path, VIDEO_FORMATS, "--video")
        check_fps(fps)
        self.path = Path(path)
        self.label = str(path)
        self.fps = fps
        self.size: tuple[int, int] | None = None
        self._proc: subprocess.Popen | None = None
        self._log: collections.deque[str] = collections.deque(maxlen=20)
        self._reader: threading.Thread | None = None
        self._file: AtomicFile | None = AtomicFile(self.path, "--video")
        self.frames = 0

    def _command(self, width: int, height: int) -> list[str]:
        assert self._file is not None
        return [
            self._ffmpeg.get_ffmpeg_exe(),
            "-y",
            "-nostdin",
            "-f", "rawvideo",
            "-pix_fmt", "rgb24",
            "-s", f"{width}x{height}",
            "-r", str(self.fps),
            "-i", "pipe:0",
            "-an",
            "-c:v", "libx264",
            "-pix_fmt", "yuv420p",  # even sides: never rescaled
            "-crf", str(CRF),
            "-v", "error",
            "-f", "mp4",
            str(self._file.tmp),
        ]  # fmt: skip

    def _start(self, width: int, height: int) -> None:
        check_frame_size(width, height)
        # a signal must not arrive between ffmpeg's start and its handle: the
        # cleanup would not end it, and it would write the file once removed
        with signals_deferred():
            try:
                proc = subprocess.Popen(
                    self._command(width, height),
                    stdin=subprocess.PIPE,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE,
                    start_new_session=True,
                )
            except OSError as e:
                raise RenderError(f"--video: cannot start ffmpeg: {e.strerror or e}") from None
            self._proc = proc
        # ffmpeg's messages, kept for the error (a thread: a full pipe would stall ffmpeg)
        self._reader = threading.Thread(target=self._read_log, args=(proc.stderr,), daemon=True)
        self._reader.start()
        self.size = (width, height)

    def _read_log(self, stream) -> None:
        for raw in stream:
            line = raw.decode("utf-8", "replace").strip()
            if line:
                self._log.append(line)
        stream.close()

    def _failure(self, fallback: str) -> WriteError:
        """The reason ffmpeg gave: a system error it names (``No space left on
        device``), else its last message without its ``[mux @ 0x..]`` tag."""
        if self._reader is not None:
            self._reader.join(timeout=5)
        lines = [re.sub(r"^(\[[^]]*\]\s*)+", "", line) for line in self._log]
        lines = [line for line in lines if line and not line.startswith("Last message")]
        system = [e for e in _SYSTEM_ERRORS if any(e in line for line in lines)]
        reason = system[0] if system else lines[-1] if lines else fallback
        return WriteError("--video", self.label, f"ffmpeg failed: {reason}")

    def append(self, frame: np.ndarray) -> None:
        """Add one RGB frame, shape (height, width, 3), uint8.

        :class:`~apf_mujoco.output.Interrupted` when a signal arrived before (its
        first :class:`~apf_mujoco.output.Interrupted` may have been lost in the
        renderer's libraries, which turn errors into others or swallow them)."""
        raise_if_interrupted()
        if self._file is None:
            raise ValueError(f"{self.label}: the video is closed")
        frame = np.ascontiguousarray(frame, dtype=np.uint8)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"a frame must be (height, width, 3) RGB, not {frame.shape}")
        height, width = frame.shape[:2]
        if self._proc is None:
            self._start(width, height)
        elif (width, height) != self.size:
            raise ValueError(f"frame size {width}x{height} differs from the first {self.size}")
        assert self._proc is not None and self._proc.stdin is not None
        try:
            self._proc.stdin.write(memoryview(frame).cast("B"))
        except OSError as e:  # ffmpeg has stopped (e.g. the disk is full)
            self._proc.wait()
            raise self._failure(_reason_of(e)) from None
        self.frames += 1

    def _stop(self) -> None:
        """End ffmpeg now (the file is discarded)."""
        proc = self._proc
        if proc is None:
            return
        with contextlib.suppress(OSError):
            proc.kill()
        with contextlib.suppress(OSError):
            proc.stdin.close()
        proc.wait()

    def _finish(self) -> None:
        """Let ffmpeg write the file's end and check that it did."""
        proc = self._proc
        if proc is None:
            return
        with contextlib.suppress(OSError):  # ffmpeg ended early: its status says why
            proc.stdin.close()
        try:
            status = proc.wait()
        except BaseException:
            self._stop()
            raise
        if status != 0:
            raise self._failure(f"exit status {status}")

    def close(self, *, keep: bool = True) -> None:
        """Finish the file; ``keep=False`` discards it (e.g. after an error).

        :class:`~apf_mujoco.output.WriteError` when ffmpeg could not write it.
        """
        file = self._file
        if file is None:
            return
        self._file = None
        try:
            if keep and self.frames:
                self._finish()
            else:
                self._stop()
        except BaseException:
            file.discard()
            raise
        finally:
            self._proc = None
        if keep and self.frames:
            file.commit()
        else:
            file.discard()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)

    def __del__(self) -> None:  # never leave ffmpeg or a temp file behind
        # try/except, not contextlib: at interpreter exit the module may be gone
        try:  # noqa: SIM105
            self.close(keep=False)
        except Exception:
            pass


def _reason_of(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__
