"""Compiled or interpreted kernels, and a fresh install's compile in the background.

The planning kernels (APF stepping, clearance queries, the geodesic searches)
are numba functions whose machine code is cached on disk, in a folder keyed by
the package's sources (:mod:`apf_mujoco`). Compiling them all takes a minute
or more, once after installing and once after any change of the sources. Their
Python source computes the same results, to the bit
(``tests/test_kernel_mode.py``), some 30-80 times slower: the ten cases of
``paper_like`` plan in about 1.5 s that way.

So the first ``apf-mujoco plan`` or ``run`` after installing need not wait for
the compiler. With the kernels not yet cached it runs their Python source
(*interpreted*) while one background process compiles them into the cache, and
switches to the compiled kernels at the first plan or replanning step after they
are there (:func:`switch_when_ready`), or inside a long plan at the next point
where no kernel runs (:func:`poll`): never inside a kernel, so a case may be
planned partly one way, partly the other, with the same result.

``APF_MUJOCO_KERNELS`` chooses:

* ``auto`` (default): as above for the commands that allow it (``apf-mujoco
  plan``, ``apf-mujoco run``, the demo); everything else (the Python API, the
  benchmarks, sweeps) compiles first, as it times what it runs;
* ``compiled``: always compile first (in the foreground, as before);
* ``interpreted``: never compile (the Python source throughout: for stepping
  through a kernel in a debugger).

The swap replaces every numba dispatcher bound to a name of a module of the
package by the Python function it wraps (and back): the kernels call each other
through their modules' globals, so all of them run the one way or the other.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import pkgutil
import subprocess
import sys
import time
from pathlib import Path
from typing import ClassVar

__all__ = [
    "ENV",
    "MODES",
    "KernelModeError",
    "choose_kernels",
    "kernels_ready",
    "mark",
    "mark_ready",
    "mode",
    "on_switch",
    "poll",
    "requested_mode",
    "since",
    "switch_when_ready",
    "use_compiled",
    "use_interpreted",
]

#: The environment variable that chooses (see the module's docstring).
ENV = "APF_MUJOCO_KERNELS"
MODES = ("auto", "compiled", "interpreted")
#: The packages whose modules hold kernels (imported whole before a swap).
KERNEL_PACKAGES = ("apf_mujoco.planning", "apf_mujoco.maps")
#: How often (s) an interpreted process looks for the finished compile.
CHECK_EVERY_S = 0.5
#: The background compile's program (``python -m COMPILE_MODULE LOCK``).
COMPILE_MODULE = "apf_mujoco.planning.compile_kernels"


class KernelModeError(ValueError):
    """``APF_MUJOCO_KERNELS`` holds something else than one of :data:`MODES`."""


class _State:
    mode = "compiled"
    sensed = True  # whether this process waits for the sensed-world kernels too
    background = False  # a compile runs (or ran) in the background for this process
    swapped: ClassVar[list[tuple[object, str, object]]] = []
    on_switch: ClassVar[list] = []  # called after each switch to the compiled kernels
    switches = 0  # interpreted -> compiled switches so far
    last_check = 0.0


def requested_mode() -> str:
    """The mode ``APF_MUJOCO_KERNELS`` asks for (default ``auto``); a
    :class:`KernelModeError` naming the variable for anything else."""
    raw = os.environ.get(ENV, "")
    value = raw.strip().lower() or "auto"
    if value not in MODES:
        raise KernelModeError(f"{ENV}={raw!r}: expected one of {', '.join(MODES)}")
    return value


def mode() -> str:
    """``compiled`` or ``interpreted``: how this process runs the kernels now."""
    return _State.mode


def mark() -> tuple[str, int]:
    """Where this process stands now, for :func:`since`."""
    return _State.mode, _State.switches


def since(start: tuple[str, int]) -> str:
    """How the kernels ran since ``start`` (a :func:`mark`): ``compiled``,
    ``interpreted`` or ``interpreted, then compiled`` (the ``kernels`` field
    of the command line's results)."""
    was, switched = start
    if was == "interpreted" and _State.switches > switched:
        return "interpreted, then compiled"
    return _State.mode


def _cache_dir() -> Path | None:
    """numba's cache folder (set by :mod:`apf_mujoco` unless the user set it)."""
    path = os.environ.get("NUMBA_CACHE_DIR", "")
    return Path(path) if path else None


@functools.cache
def _tag() -> str:
    """What a cache's kernels were compiled for: the Python, numba and numpy
    (numba keeps one set of kernels per Python in the same folder). Once per
    process: the modules' own versions (the packages' metadata took 60 ms)."""
    import numba
    import numpy

    return f"{sys.implementation.cache_tag}-numba{numba.__version__}-numpy{numpy.__version__}"


def _file(kind: str) -> Path | None:
    """The file of ``kind`` (ready, failed, compiling, compile-log) in the cache
    folder, named for this Python (:func:`_tag`); None without a cache folder."""
    cache = _cache_dir()
    return None if cache is None else cache / f"apf-mujoco-{kind}-{_tag()}"


def kernels_ready(sensed: bool = True) -> bool:
    """Whether every kernel a plan and, with ``sensed``, a sensed episode use is
    in the cache (:func:`mark_ready` was called after compiling them, for this
    Python). The background compile does the plans' kernels first."""
    for kind in ("ready",) if sensed else ("ready", "ready-plans"):
        ready = _file(kind)
        if ready is not None and ready.is_file():
            return True
    return False


def _compile_failed() -> bool:
    failed = _file("failed")
    return failed is not None and failed.is_file()


def mark_ready(sensed: bool = True) -> None:
    """Record that the cache holds every kernel of a plan and, with ``sensed``,
    of a sensed episode (called by :func:`~apf_mujoco.planning.planners.warm_up`
    once it has loaded or compiled them). A cache that cannot be written stays
    unmarked."""
    ready, failed = _file("ready" if sensed else "ready-plans"), _file("failed")
    if ready is None:
        return
    with contextlib.suppress(OSError):
        ready.parent.mkdir(parents=True, exist_ok=True)
        tmp = ready.with_name(f"{ready.name}.{os.getpid()}.tmp")
        tmp.write_text(f"{time.time():.0f}\n")
        os.replace(tmp, ready)
        if failed is not None and sensed:
            failed.unlink(missing_ok=True)


def _kernel_dispatchers() -> list[tuple[object, str, object]]:
    """Every (module, name, dispatcher) of the package's loaded modules, after
    importing every module of :data:`KERNEL_PACKAGES`."""
    from numba.core.dispatcher import Dispatcher

    for package in KERNEL_PACKAGES:
        pkg = importlib.import_module(package)
        for info in pkgutil.walk_packages(pkg.__path__, f"{package}."):
            importlib.import_module(info.name)
    found = []
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "apf_mujoco" or name.startswith("apf_mujoco.")):
            continue
        for attr, value in list(vars(module).items()):
            if isinstance(value, Dispatcher):
                found.append((module, attr, value))
    return found


def use_interpreted() -> int:
    """Run the kernels' Python source from now on (every dispatcher of the
    package swapped for its ``py_func``); the number of names swapped."""
    if _State.mode != "interpreted":
        _State.swapped = _kernel_dispatchers()
        for module, attr, dispatcher in _State.swapped:
            setattr(module, attr, dispatcher.py_func)
        _State.mode = "interpreted"
    return len(_State.swapped)


def use_compiled() -> None:
    """Run the compiled kernels from now on (the swap of :func:`use_interpreted` undone)."""
    if _State.mode == "interpreted":
        for module, attr, dispatcher in _State.swapped:
            setattr(module, attr, dispatcher)
        _State.swapped = []
        _State.mode = "compiled"
        _State.switches += 1


def switch_when_ready(load: bool = True) -> bool:
    """In a process that runs interpreted while the kernels compile in the
    background: switch to them once they are cached (looked at every
    :data:`CHECK_EVERY_S` at most), then, with ``load``, call the
    :func:`on_switch` loaders. Call it where no kernel runs (before a plan, at
    a replanning step). Whether this call switched."""
    if _State.mode != "interpreted" or not _State.background:
        return False
    now = time.monotonic()
    if now - _State.last_check < CHECK_EVERY_S:
        return False
    _State.last_check = now
    if not kernels_ready(_State.sensed):
        return False
    use_compiled()
    for loader in list(_State.on_switch) if load else []:
        loader(_State.sensed)
    return True


def poll() -> None:
    """A point inside a long plan where no kernel runs (the APF's loop, a
    search's resumption, a map's preparation): switch to the compiled kernels
    once they are cached, without loading them first (each loads at its
    first call), so that one long interpreted plan does not outlast the
    compile by much. Next to nothing in a compiled process."""
    if _State.mode == "interpreted" and _State.background:
        switch_when_ready(load=False)


def on_switch(load) -> None:
    """Call ``load(sensed)`` after every switch of :func:`switch_when_ready`
    (``sensed``: whether the process waited for the sensed-world kernels; the
    planner loads its compiled kernels there, before the next timed plan)."""
    if load not in _State.on_switch:
        _State.on_switch.append(load)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _lock() -> Path | None:
    """Take the background compile's lock (a file holding the compiler's pid);
    None when another process compiles already. A lock whose process has gone
    is taken over."""
    lock = _file("compiling")
    assert lock is not None
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and _pid_alive(pid):
                return None
            lock.unlink(missing_ok=True)
            continue
        os.close(fd)
        return lock
    return None


def _start_background_compile() -> bool:
    """Start one process that compiles every kernel into the cache (unless one
    runs already); whether a compile now runs. False when none can be started
    (no cache folder, one that cannot be written, no process)."""
    if _cache_dir() is None:
        return False
    try:
        lock = _lock()
        if lock is None:
            return True  # another command's compile is running
        log = open(_file("compile-log"), "wb")  # noqa: SIM115 -- handed to the child
    except OSError:
        return False
    env = {**os.environ, ENV: "compiled"}
    try:
        with log:
            child = subprocess.Popen(
                [sys.executable, "-m", COMPILE_MODULE, str(lock)],
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # not stopped with this command (Ctrl-C)
                close_fds=True,
            )
        lock.write_text(f"{child.pid}\n")
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    return True


def choose_kernels(allow_interpreted: bool, sensed: bool = True) -> str:
    """Decide, before the first plan, how this process runs the kernels (see the
    module's docstring); the mode chosen. ``allow_interpreted``: whether this
    command may start interpreted while the kernels compile in the background
    (the command line's ``plan`` and ``run``); ``sensed``: whether it needs the
    sensed-world kernels too (``plan`` does not: it switches once the plans'
    kernels are compiled, the first half of the compile). Once chosen, later
    calls only switch to the compiled kernels when they are ready."""
    asked = requested_mode()
    if _State.mode == "interpreted":
        switch_when_ready()
        return _State.mode
    if asked == "interpreted":
        use_interpreted()
        return _State.mode
    if asked == "compiled" or not allow_interpreted or kernels_ready(sensed) or _compile_failed():
        return _State.mode
    if "numba.core.dispatcher" in sys.modules and _compiled_already():
        return _State.mode  # this process has compiled kernels loaded: keep them
    if not _start_background_compile():
        return _State.mode
    use_interpreted()
    _State.background = True
    _State.sensed = sensed
    _State.last_check = time.monotonic()
    print(
        "apf-mujoco: the compiled kernels are not cached yet (first run after installing "
        "or changing the sources): compiling them in the background, once (a minute or "
        f"two; log: {_file('compile-log')}); until they are there this command runs "
        "their Python source: the same results, plans 30-80 x slower "
        f"({ENV}=compiled waits for the compiler instead)",
        file=sys.stderr,
    )
    return _State.mode


def _compiled_already() -> bool:
    """Whether a kernel of the package has machine code in this process."""
    return any(d.signatures for _, _, d in _kernel_dispatchers())
