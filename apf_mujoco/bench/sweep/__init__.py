"""``apf-mujoco sweep``: a resumable, shardable grid of world families x seeds x planners.

A sweep runs every combination of world family (:mod:`apf_mujoco.bench.families`),
world side, seed, planner and knowledge level, in one of two modes:

* ``plan``: the planner on the case's static map, geometry only, as
  ``apf-mujoco plan`` does (so only knowledge ``known``: ``plan`` plans on
  the whole static map whatever the case's knowledge);
* ``run``: the case driven in MuJoCo, as ``apf-mujoco run`` does
  (:func:`apf_mujoco.sim.episode.run_episode`); knowledge ``partial`` and
  ``unknown`` replan every control step from the rangefinders.

Each combination -- a *world* of the sweep, keyed by :class:`WorldKey` (mode,
family, size, seed, planner, knowledge) -- is one job, and its result one JSON
line appended to the output file as soon as it is finished (flushed and
fsynced). The line holds the key, the sweep's :meth:`SweepConfig.settings`,
the world (name, obstacles) and one record per case (:func:`run_world`):
success, reason, path length (``path_length_m``: planned in ``plan`` mode,
driven in ``run`` mode; for successes only), the optimum (``optimal_m``, the
family benchmark's
:func:`~apf_mujoco.bench.family_benchmark.visibility_shortest_path` on the
static map, within ``optimum_time_limit`` seconds; ``optimum_status`` says
``ok``, ``timeout``, ``unreachable`` or ``skipped`` with ``optimum="none"``,
and then there is no ratio) and their ``ratio``, plan time; in ``run`` mode
also collided, contacts, driven and planned length, control steps, simulated
time, least clearance and the median replan time. A planned path counts as a
success only when an independent check finds it collision-free and joining
start and goal (:func:`~apf_mujoco.bench.family_benchmark.judge_path`), so its
ratio is >= 1; a drive ends within ``goal_tol`` (0.1 m) of the goal, so a
driven ratio may be a little below 1. Lines are appended in the order the
worlds finish (the grid's order only in this process).

The user's own scenario files (``--scenarios FILE ...``,
:mod:`~apf_mujoco.bench.sweep.scenario_files`) join the grid as families
``file:<name>`` (the file's name without its extension) of one world each,
every case of the file run: x planners x knowledge levels, not x sizes x seeds
(the key's size is the world's larger side, its seed 0). Every file is loaded
and validated before any world runs; a row records the file and the SHA-256 of
its bytes, and resuming with a changed file is refused.

Resuming: a sweep whose output already holds rows skips the worlds found
there, so an interrupted sweep rerun with the same options carries on where it
stopped. An incomplete last line (from a write cut short) is dropped and that
world run again. Rows of the same mode written with other settings (cases per
world, optimum, time limit, rules, switched-off mechanisms) are never mixed
with new ones: :class:`SweepError` naming the setting. A file locked by
another sweep is refused too, and so is a line that is no sweep row (naming
the file, the line and the field). A write that fails (a full disk) is cut
back off the file, which so ends at its last complete line: the
:class:`~apf_mujoco.output.WriteError` names the file (exit status 2 on the
command line) and the same sweep resumes once there is room.

Seeds are half-open ranges, as Python's ``range``: ``--seeds 0:10`` is seeds
0..9, so consecutive ranges (``0:10``, ``10:20``) never overlap. ``--shard
i/N`` (0 <= i < N) keeps the worlds whose key hashes to i modulo N
(:meth:`WorldKey.shard`, a CRC-32 of the key's fields): a world's shard
depends on nothing but its key and N -- not on the order of the options nor on
the rest of the grid, so a grid extended later (more seeds) keeps every
world's shard -- the N shards are disjoint and together the whole grid, and
each gets about 1/N of every family, size and planner (a hash, so the shares
vary by a few worlds). A shard's worlds are picked as the grid is enumerated
(the whole grid is never held), and a grid of more than :data:`MAX_WORLDS`
worlds is refused before any is made.

Executors (results are the same whichever runs them, apart from timings --
:data:`TIMING_KEYS`, :func:`comparable`): in this process (``jobs=1``), a local
process pool (``jobs`` workers), or Ray (``ray="auto"``, an address such as
``ray://head:10001``, or ``"local"`` for a private Ray instance of ``jobs``
CPUs; the ``cluster`` extra). On a cluster every node needs the same version
of apf-mujoco installed; a row from a worker of another version stops the sweep.

:func:`summarize` / :func:`summary_markdown` turn rows into a table per
(mode, family, size, planner, knowledge); :func:`plot_summary` draws it (the
``plot`` extra). Command line: ``apf-mujoco sweep --out FILE.jsonl ...`` and
``apf-mujoco sweep-summary FILE.jsonl ... [--plot PATH] [--md PATH]``.

The package: :mod:`~apf_mujoco.bench.sweep.grid` (the options and world keys),
:mod:`~apf_mujoco.bench.sweep.scenario_files` (the user's scenario files),
:mod:`~apf_mujoco.bench.sweep.world` (one world's row),
:mod:`~apf_mujoco.bench.sweep.rows` (the row layout, :func:`comparable`),
:mod:`~apf_mujoco.bench.sweep.executors`, :mod:`~apf_mujoco.bench.sweep.store`
(the output file), :mod:`~apf_mujoco.bench.sweep.run` (:func:`run_sweep`),
:mod:`~apf_mujoco.bench.sweep.summary`, :mod:`~apf_mujoco.bench.sweep.plots` and
:mod:`~apf_mujoco.bench.sweep.cli`.
"""

from __future__ import annotations

# What __all__ names, and (``X as X``) the old module's other public constants and types.
from apf_mujoco.bench.sweep.cli import SWEEP_EPILOG as SWEEP_EPILOG
from apf_mujoco.bench.sweep.cli import (
    add_sweep_commands,
    cmd_sweep,
    cmd_sweep_summary,
    config_from_args,
)
from apf_mujoco.bench.sweep.executors import PROBE_TIMEOUT_S as PROBE_TIMEOUT_S
from apf_mujoco.bench.sweep.executors import (
    InProcess,
    LocalPool,
    RayCluster,
    make_executor,
)
from apf_mujoco.bench.sweep.executors import Job as Job
from apf_mujoco.bench.sweep.grid import MAX_MOVERS as MAX_MOVERS
from apf_mujoco.bench.sweep.grid import MAX_SEEDS as MAX_SEEDS
from apf_mujoco.bench.sweep.grid import MAX_SHARDS as MAX_SHARDS
from apf_mujoco.bench.sweep.grid import MAX_WORLDS as MAX_WORLDS
from apf_mujoco.bench.sweep.grid import (
    MODES,
    OPTIMUM_METHODS,
    SweepConfig,
    SweepError,
    WorldKey,
    key_of,
    parse_seeds,
    parse_shard,
)
from apf_mujoco.bench.sweep.grid import ROBOT_RADIUS as ROBOT_RADIUS
from apf_mujoco.bench.sweep.plots import plot_summary
from apf_mujoco.bench.sweep.rows import SWEEP_FORMAT, TIMING_KEYS, comparable
from apf_mujoco.bench.sweep.run import Progress as Progress
from apf_mujoco.bench.sweep.run import SweepReport, run_sweep
from apf_mujoco.bench.sweep.store import OUT_FORMATS as OUT_FORMATS
from apf_mujoco.bench.sweep.store import (
    SweepFile,
    check_output,
    read_rows,
)
from apf_mujoco.bench.sweep.summary import summarize, summary_markdown
from apf_mujoco.bench.sweep.world import STANDING_RADIUS as STANDING_RADIUS
from apf_mujoco.bench.sweep.world import run_world

__all__ = [
    "MODES",
    "OPTIMUM_METHODS",
    "SWEEP_FORMAT",
    "TIMING_KEYS",
    "InProcess",
    "LocalPool",
    "RayCluster",
    "SweepConfig",
    "SweepError",
    "SweepFile",
    "SweepReport",
    "WorldKey",
    "add_sweep_commands",
    "check_output",
    "cmd_sweep",
    "cmd_sweep_summary",
    "comparable",
    "config_from_args",
    "key_of",
    "make_executor",
    "parse_seeds",
    "parse_shard",
    "plot_summary",
    "read_rows",
    "run_sweep",
    "run_world",
    "summarize",
    "summary_markdown",
]
