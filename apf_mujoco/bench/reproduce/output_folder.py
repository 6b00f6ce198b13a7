"""The output folder of a reproduction is replaced whole, never mixed.

The results are written into a temporary folder beside it (:func:`_replacing`),
which is renamed into place once complete; an interrupted (SIGINT, SIGTERM,
SIGHUP) or failed run (a full disk, say) removes that folder and leaves the
old folder as it was. Since it is replaced whole, the output folder must be
new (or empty) or an earlier output of reproduce -- nothing in it but
:data:`OUTPUT_FILES`, and a ``results.json`` that reproduce wrote -- and never
the current directory nor a folder holding it or the scenarios read; anything
else is refused before any work (:func:`_check_out_dir`).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

from apf_mujoco.bench.paper import FIGURES
from apf_mujoco.output import (
    OutputError,
    WriteError,
    check_writable,
    forget_temp,
    mark_committed,
    raise_if_interrupted,
    register_temp,
    signals_deferred,
    temp_stem,
)

__all__ = ["MAX_RESULTS_BYTES", "OUTPUT_FILES"]


#: Every file reproduce writes into its folder: a folder holding anything else is
#: not an earlier output and is never replaced.
OUTPUT_FILES: frozenset[str] = frozenset({"results.md", "results.json", *FIGURES})
#: Largest ``results.json`` read to tell an earlier output (a full run writes ~100 kB).
MAX_RESULTS_BYTES = 64 * 2**20
_NOT_OURS = "--out: must be a new folder or an earlier reproduce output"


def _check_out_dir(
    out_dir: str | os.PathLike[str], inputs: Sequence[tuple[str, str | os.PathLike[str]]] = ()
) -> Path:
    """The folder to replace (absolute; a symlink is followed), checked before any work.

    The folder is replaced whole, so it must be new (or empty) or an earlier
    output of reproduce: every entry one of :data:`OUTPUT_FILES`, and
    ``results.json`` one that reproduce wrote. Never the current directory nor
    a folder holding it or one of ``inputs`` (``(what, path)`` pairs: the
    scenario files, the ``--scenarios`` folder). Anything else is an
    :class:`~apf_mujoco.output.OutputError`, as is an :class:`OSError` while
    looking (a name too long, say).
    """
    text = os.fspath(out_dir)
    if text in ("", "."):
        why = "an empty path" if not text else "the current directory"
        raise OutputError(f"{_NOT_OURS}; {text!r} is {why}")
    given = Path(text)
    try:
        check_writable(given / "results.json", "--out")  # e.g. a file in the way
        out = Path(os.path.realpath(given) if given.is_symlink() else os.path.abspath(given))
        _check_holds_no_input(out, text, inputs)
        _check_earlier_output(out, text)
        check_writable(out.with_name(f".{temp_stem(out.name)}.new"), "--out")  # beside it
    except OSError as err:
        raise OutputError(f"--out {text!r}: {err.strerror or err}") from None
    return out


def _check_holds_no_input(
    out: Path, shown: str, inputs: Sequence[tuple[str, str | os.PathLike[str]]]
) -> None:
    """:class:`OutputError` when ``out`` is or holds the current directory or an input."""
    real = Path(os.path.realpath(out))
    for what, path in [("the current directory", os.getcwd()), *inputs]:
        inside = Path(os.path.realpath(path))
        if real == inside or real in inside.parents:
            name = what if what == "the current directory" else f"the {what} {str(path)!r}"
            verb = "is" if real == inside else "holds"
            raise OutputError(f"{_NOT_OURS}; {shown!r} {verb} {name}")


def _check_earlier_output(out: Path, shown: str) -> None:
    """:class:`OutputError` unless ``out`` is missing, empty or an earlier output."""
    if not out.is_dir():
        return  # new (a file in the way is refused by check_writable)
    with os.scandir(out) as it:
        entries = sorted(it, key=lambda e: e.name)
    names = {e.name for e in entries}
    for e in entries:
        if e.name not in OUTPUT_FILES or not e.is_file(follow_symlinks=False):
            none = "" if "results.json" in names else " and no results.json"
            raise OutputError(
                f"{_NOT_OURS}; {shown!r} holds {e.name!r}{none}, not a file reproduce writes "
                "(the folder is replaced whole)"
            )
    if entries and "results.json" not in names:
        raise OutputError(f"{_NOT_OURS}; {shown!r} holds no results.json")
    if entries and not _is_results_file(out / "results.json"):
        raise OutputError(
            f"{_NOT_OURS}; {shown!r} holds a results.json that reproduce did not write "
            "(no 'meta' naming the paper, or no 'figures')"
        )


def _is_results_file(path: Path) -> bool:
    """Whether ``path`` is a ``results.json`` that reproduce wrote (its ``meta``
    names the paper and the package version, its ``figures`` list the figures)."""
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_RESULTS_BYTES + 1)
        if len(raw) > MAX_RESULTS_BYTES:
            return False
        data = json.loads(raw)
    except (OSError, ValueError, RecursionError):
        return False
    if not isinstance(data, dict):
        return False
    meta = data.get("meta")
    return (
        isinstance(meta, dict)
        and isinstance(meta.get("paper"), str)
        and "package_version" in meta
        and isinstance(data.get("figures"), list)
    )


@contextlib.contextmanager
def _replacing(out: Path, name: str | os.PathLike[str] | None = None) -> Iterator[Path]:
    """Yield a new empty folder beside ``out``; when the block completes it replaces
    ``out`` whole, when it raises it is removed (``out`` is left as it was).

    A write that fails in the block (a full disk) is an :class:`OutputError`
    naming the folder (``name``, default ``out``) and the reason.
    """
    shown = str(out if name is None else name)
    made = [d for d in (out.parent, *out.parent.parents) if not d.exists()]
    with signals_deferred():  # registered before a signal can act
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=f".{temp_stem(out.name)}.new-", dir=out.parent))
        except OSError as err:
            raise OutputError(f"output folder {shown!r}: {err.strerror or err}") from None
        register_temp(tmp, folder=True)  # removed on a signal, whatever runs then
    try:
        try:
            yield tmp
        except WriteError as err:
            raise OutputError(f"output folder {shown!r}: cannot write: {err.reason}") from None
        except OSError as err:
            reason = err.strerror or str(err)
            raise OutputError(f"output folder {shown!r}: cannot write: {reason}") from None
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o777 & ~umask)  # mkdtemp makes 0700; results are for sharing
        try:  # what was checked before the run still holds (nothing was put in since)
            _check_earlier_output(out, shown)
        except OSError as err:
            raise OutputError(f"output folder {shown!r}: {err.strerror or err}") from None
        with signals_deferred():  # swapped whole and marked before a signal can act
            raise_if_interrupted()
            _swap_in(tmp, out)
            mark_committed()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in made:  # the folders made for it, if still empty
            try:
                d.rmdir()
            except OSError:
                break
        raise
    finally:
        forget_temp(tmp)


def _swap_in(new: Path, out: Path) -> None:
    """Rename ``new`` to ``out``; an existing ``out`` is moved aside first, deleted after."""
    try:
        if not out.exists():
            os.rename(new, out)
            return
        old = Path(tempfile.mkdtemp(prefix=f".{temp_stem(out.name)}.old-", dir=out.parent))
        old.rmdir()  # a free name beside ``out``
        os.rename(out, old)
    except OSError as err:
        raise OutputError(f"output folder {str(out)!r}: {err.strerror or err}") from None
    try:
        os.rename(new, out)
    except BaseException as err:
        os.rename(old, out)
        if isinstance(err, OSError):
            raise OutputError(f"output folder {str(out)!r}: {err.strerror or err}") from None
        raise
    shutil.rmtree(old, ignore_errors=True)
