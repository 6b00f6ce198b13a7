"""Command-line pieces shared by the commands (``reproduce``, ``generate``, ``sweep``, ``run``).

Their parsers raise :class:`UsageError` instead of exiting, so each ``main``
prints one line and returns exit code 2; ``--help`` shows every option's default.
The process pools of ``sweep``, ``reproduce`` and the families benchmark share
how their workers start (:func:`no_sigint_in_workers`, :func:`end_with_parent`)
and how they are stopped (:func:`stop_pool`).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from concurrent.futures import ProcessPoolExecutor

__all__ = [
    "Parser",
    "UsageError",
    "end_with_parent",
    "from_main_thread",
    "int_at_least",
    "no_sigint_in_workers",
    "parse_args",
    "positive_number",
    "stop_pool",
    "whole_number",
]


class UsageError(Exception):
    """Bad command-line input; its message is printed as is."""


class DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: ...)`` to every option's help, except where there is none
    (required options, and those whose help says what ``None`` stands for)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.required or action.default is None:
            return action.help
        if isinstance(action.default, (tuple, list)):  # nargs=N: as it is typed, ``20 20``
            shown = " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in action.default)
            return f"{action.help} (default: {shown})"
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` that raises :class:`UsageError` on bad input
    and shows the defaults in ``--help``."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def parse_args(
    parser: argparse.ArgumentParser, argv: Sequence[str] | None, prefix: str = "error"
) -> argparse.Namespace | int:
    """The parsed arguments, or the exit code to return: 2 after printing
    ``{prefix}: {message}`` for bad input, 0 after ``--help``."""
    try:
        return parser.parse_args(None if argv is None else list(argv))
    except UsageError as err:
        print(f"{prefix}: {err}", file=sys.stderr)
        return 2
    except SystemExit as exit_:  # --help
        return exit_.code if isinstance(exit_.code, int) else 0


def int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return value

    return parse


def positive_number(text: str) -> float:
    """An argparse ``type``: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


@contextlib.contextmanager
def no_sigint_in_workers() -> Iterator[None]:
    """Block SIGINT while the pool starts its workers: they inherit the blocked signal
    and so a Ctrl-C (sent to the whole process group) never reaches one still
    starting up, before the worker's initializer ignores it. The parent gets its
    SIGINT as soon as the block ends; any interruption is held back until then
    (:func:`~apf_mujoco.output.signals_deferred`), so that none is raised inside
    the pool's ``submit``, between a worker's start and the pool knowing of it
    (an unknown worker would never be ended, and the exit would wait for it)."""
    from apf_mujoco.output import signals_deferred

    if not hasattr(signal, "pthread_sigmask"):
        with signals_deferred():
            yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        with signals_deferred():
            yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def from_main_thread() -> bool:
    """Whether a pool made now starts its workers from the main thread: Linux's
    parent-death signal follows the *thread* that started a process, so a pool
    started from another one passes ``pdeathsig=False`` (its watchdog remains)."""
    return threading.current_thread() is threading.main_thread()


#: Linux's ``prctl`` option that signals a process when its parent dies.
_PR_SET_PDEATHSIG = 1
#: Seconds between two looks of a worker's watchdog at its parent.
WATCHDOG_S = 1.0


def end_with_parent(*, pdeathsig: bool = True, every_s: float = WATCHDOG_S) -> None:
    """In a pool worker (call it first in the initializer): end this process when
    its parent dies, even by ``kill -9``, instead of waiting for work forever.

    On Linux the kernel kills it at once (``prctl(PR_SET_PDEATHSIG, SIGKILL)``,
    through ctypes; ``pdeathsig=False`` skips it); everywhere a daemon thread
    watches the parent -- the end of its process (multiprocessing's sentinel)
    and ``os.getppid()`` no longer being it -- every ``every_s`` seconds, and
    ends this process when it is gone. A parent already gone ends it at once."""
    import ctypes
    import multiprocessing

    parent = multiprocessing.parent_process()
    parent_pid = parent.pid if parent is not None and parent.pid else os.getppid()
    if pdeathsig and sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError, TypeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:  # died before prctl could take effect
        os._exit(1)
    sentinel = getattr(parent, "sentinel", None) if parent is not None else None
    watch = threading.Thread(
        target=_watch_parent, args=(parent_pid, sentinel, every_s), daemon=True
    )
    watch.start()


def _watch_parent(parent_pid: int, sentinel: int | None, every_s: float) -> None:
    """:func:`end_with_parent`'s watchdog: ``os._exit`` once the parent is gone."""
    import multiprocessing.connection

    while os.getppid() == parent_pid:
        if sentinel is None:
            threading.Event().wait(every_s)
        elif multiprocessing.connection.wait([sentinel], timeout=every_s):
            break  # the parent's end of the pipe closed: it has exited
    os._exit(1)


#: Seconds a worker is given to end after SIGTERM before it is killed.
STOP_GRACE_S = 5.0


def stop_pool(pool: ProcessPoolExecutor, grace_s: float = STOP_GRACE_S) -> None:
    """Cancel the jobs not started and end the workers now, not after their current
    job: SIGTERM, then SIGKILL for any still running ``grace_s`` later."""
    # The pool's processes and manager thread are private, but Python < 3.14 has
    # no public way to end them.
    workers = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in workers:
        with contextlib.suppress(OSError, ValueError):
            process.terminate()
    for process in workers:
        process.join(timeout=grace_s)
        if process.is_alive():
            with contextlib.suppress(OSError, ValueError):
                process.kill()
            process.join(timeout=grace_s)
    # the manager thread sees its workers gone and ends; joining it here keeps its
    # exit hook from writing to a closed pipe at interpreter exit ("Exception
    # ignored ... _python_exit" on stderr after a signal)
    if manager is not None:
        manager.join(timeout=4 * grace_s)
    pool.shutdown(wait=True)


def whole_number(lo: int, hi: int, *, even: bool = False) -> Callable[[str], int]:
    """An argparse ``type``: a whole number in ``lo..hi`` (and even, if asked)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {v}")
        if even and v % 2:
            raise argparse.ArgumentTypeError(f"must be even (H.264 in yuv420p), got {v}")
        return v

    return parse
