"""The background compile of :mod:`apf_mujoco.planning.kernel_mode`:
``python -m apf_mujoco.planning.compile_kernels LOCK``.

Loads or compiles every kernel into numba's cache
(:func:`~apf_mujoco.planning.planners.warm_up`, which then marks the cache
ready) and gives up the lock file ``LOCK`` at the end. A failure is recorded
beside it, so that later commands compile in the foreground and show it.
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from apf_mujoco.planning import kernel_mode
from apf_mujoco.planning.planners import warm_up


def compile_kernels(lock: Path) -> int:
    """Every kernel compiled into the cache; 0 (a failure raises, recorded)."""
    try:
        warm_up(sensed=True)
        return 0
    except BaseException as e:
        failed = kernel_mode._file("failed")
        if failed is not None:
            with contextlib.suppress(OSError):
                failed.write_text(f"{type(e).__name__}: {e}\n")
        raise
    finally:
        with contextlib.suppress(OSError, ValueError):
            if int(lock.read_text().strip() or 0) in (os.getpid(), 0):
                lock.unlink()


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(f"usage: python -m {__name__} LOCK", file=sys.stderr)
        return 2
    return compile_kernels(Path(argv[0]))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
