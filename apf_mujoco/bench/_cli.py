"""Command-line pieces shared by the commands (``reproduce``, ``generate``, ``sweep``, ``run``).

Their parsers raise :class:`UsageError` instead of exiting, so each ``main``
prints one line and returns exit code 2; ``--help`` shows every option's default.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import sys
from collections.abc import Callable, Iterator, Sequence

__all__ = [
    "Parser",
    "UsageError",
    "int_at_least",
    "no_sigint_in_workers",
    "parse_args",
    "positive_number",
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
    SIGINT as soon as the block ends."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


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
