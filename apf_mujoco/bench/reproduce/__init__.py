"""Regenerate the seed paper's evaluation from scratch: tables, JSON and figures.

Li, Tamura, Yamashita, Asama (2013), *Int. J. Mechatronics and Automation*
3(3), evaluate the improved APF with regression search (RS) in five
experiments; :func:`reproduce` redoes each on our worlds (``paper_like`` and
``dynamic``, packaged in :mod:`apf_mujoco.scenarios`, or read from another folder)
and writes ``results.md`` (Markdown tables), ``results.json`` (the same numbers)
and one PNG per figure into an output folder:

=====================  =====================================================
static (Figs. 13-15)   the ten ``paper_like`` cases: success of the
                       traditional ``apf``; path length of ``improved-apf``,
                       ``improved-apf-rs``, ``bidirectional-apf`` and
                       ``bidirectional-apf-rs``, each
                       over the true shortest path; median plan times; means
                       next to the paper's 32.12 m / 20.06 m and 2.1 / 3.6 ms
                       (C++). ``fig13_paths.png``, ``fig14_path_length.png``,
                       ``fig15_plan_time.png``
peers                  OMPL RRTConnect and RRT* (each + ``simplifyMax``) on the
                       same C-space keeping ``D0`` (:mod:`apf_mujoco.bench.peers`),
                       in the same tables; plus RRT* given our RS plan time
                       ("at equal time")
moving (Fig. 17)       control steps to catch each moving target of
                       ``dynamic.yaml`` in MuJoCo, improved APF with and
                       without RS. ``fig17_time_steps.png``
parameters (Figs.      path length on cases c1-c3 as ``k``, ``eta`` and
22-24)                 ``rho0`` vary. ``fig22_k.png``, ``fig23_eta.png``,
                       ``fig24_rho0.png``
bidirectional (Figs.   bidirectional vs one-way: length and plan-time ratio,
25-26)                 the paper's variant (improved-APF paths compared) and
                       ours (RS paths). ``fig25_bidirectional_length.png``,
                       ``fig26_bidirectional_time.png``
=====================  =====================================================

This package runs the experiments and assembles their numbers;
:mod:`apf_mujoco.bench.report` turns them into ``results.md`` and the figures,
and :mod:`apf_mujoco.bench.paper` holds what the paper reports and compares.
Its modules: :mod:`.config` (what a run runs), :mod:`.jobs` (the experiments,
one job each), :mod:`.pool` (the worker processes), :mod:`.assembly`
(``results.json`` from the jobs' results), :mod:`.output_folder` (replacing the
output folder whole), :mod:`.runner` (:func:`reproduce`) and :mod:`.command`
(the command line).

The work is cut into jobs (one per static case, per moving case and planner,
per parameter value, plus the shortest paths) run by a
:class:`~concurrent.futures.ProcessPoolExecutor` (``workers=1``: in this
process). Every random choice is seeded from ``seed`` and the job's name only,
and results are assembled in case order, so the numbers do not depend on
``workers`` -- except what is measured on a clock: plan times, and RRT*, which
runs for a fixed time and so gets further on a faster or idler machine
(:func:`without_timing` strips all of that).

Timing: each job measures its plan times itself, one plan after the other; with
``workers`` processes on a machine with as many cores they run side by side, so
they compete for caches and memory bandwidth (and for the cores, if there are
fewer). ``workers=1`` gives the quietest times.

The output folder is replaced whole, never mixed: the results are written into
a temporary folder beside it, which is renamed into place once complete; an
interrupted (SIGINT, SIGTERM, SIGHUP) or failed run (a full disk, say) removes
that folder, ends the worker processes and leaves the old folder as it was.
Since it is replaced whole, the output folder must be new (or empty) or an
earlier output of reproduce -- nothing in it but :data:`OUTPUT_FILES`, and a
``results.json`` that reproduce wrote -- and never the current directory nor a
folder holding it or the scenarios read; anything else is refused before any work.

Run ``python -m apf_mujoco.bench.reproduce --out DIR [--fast] [--workers N] [--seed S]
[--scenarios DIR]``. ``--fast`` is a smoke run (cases c1-c3, one moving target,
three values per parameter, three repeats, a short RRT* budget) that takes well
under a minute.
"""

from __future__ import annotations

# Names not in __all__ are imported as themselves (``X as X``): importable here as
# before the split.
from apf_mujoco.bench.measurement import machine_description
from apf_mujoco.bench.paper import FIGURES, PAPER
from apf_mujoco.bench.paper import MOVING_PLANNERS as MOVING_PLANNERS
from apf_mujoco.bench.paper import OURS as OURS
from apf_mujoco.bench.paper import PAPER_CITATION as PAPER_CITATION
from apf_mujoco.bench.paper import PARAM_PLANNERS as PARAM_PLANNERS
from apf_mujoco.bench.paper import PEER_LABELS as PEER_LABELS
from apf_mujoco.bench.paper import RULES_PLANNERS as RULES_PLANNERS
from apf_mujoco.bench.report import summary_table
from apf_mujoco.bench.reproduce.assembly import TIMING_KEYS as TIMING_KEYS
from apf_mujoco.bench.reproduce.assembly import without_timing
from apf_mujoco.bench.reproduce.command import build_parser, main
from apf_mujoco.bench.reproduce.config import MIN_EQUAL_TIME_MS as MIN_EQUAL_TIME_MS
from apf_mujoco.bench.reproduce.config import (
    MOVING_SCENARIO,
    STATIC_SCENARIO,
    RunConfig,
    run_config,
    scenario_file,
)
from apf_mujoco.bench.reproduce.jobs import Job as Job
from apf_mujoco.bench.reproduce.output_folder import MAX_RESULTS_BYTES as MAX_RESULTS_BYTES
from apf_mujoco.bench.reproduce.output_folder import OUTPUT_FILES as OUTPUT_FILES
from apf_mujoco.bench.reproduce.runner import reproduce

__all__ = [
    "FIGURES",
    "MOVING_SCENARIO",
    "PAPER",
    "STATIC_SCENARIO",
    "RunConfig",
    "build_parser",
    "machine_description",
    "main",
    "reproduce",
    "run_config",
    "scenario_file",
    "summary_table",
    "without_timing",
]
