"""Seeded world families: mazes, office floors, occupancy grids, forests, paper-like
worlds, warehouses, cities, caves and dense grids.

:func:`family_scenario` builds one world of a family with ``n_cases`` hard cases
in it, deterministically from an integer seed (a :class:`numpy.random.Generator`),
through :func:`~apf_mujoco.planning.scenario.scenario_from_dict`, so the result
satisfies every validity rule of ``SCENARIO.md``. Worlds are square, ``size`` m
on a side (meant for 20-100 m; anything from :data:`MIN_SIZE` to
:data:`MAX_SIZE` is accepted).

Every case is **solvable by construction**: its start and goal keep a C-space
clearance of at least ``margin`` (default 0.2 m, the RS margin ``D0``) from every
obstacle and the border, they are at least ``separation`` x ``size`` apart
(default half the side, so the cases are hard), and they lie in the same
connected component of free C-space -- chosen from the components of
:meth:`WorldView.free_space` and confirmed with :meth:`WorldView.connected` in
the final world. A world in which no such cases are found (possible only for the
random families ``grid``, ``paper_like`` and ``dense_grid``, and for small
caves) is redrawn, at most ``max_tries`` times, then :class:`GenerationError`
is raised.

Families and their options (``family_options``; all lengths in metres):

``maze``        a perfect maze (randomised depth-first search, the "recursive
                backtracker", on a square cell grid) filling the world, its
                outer wall the world border; thin box walls, collinear wall
                pieces merged into one box. ``corridor_width`` (default 4 robot
                diameters; the cells are stretched to fill the world, so
                corridors are at least this wide), ``wall_thickness`` (0.15),
                ``loops`` (0.0: a fraction of the remaining inner walls knocked
                out, giving several routes).
``rooms``       an office floor: a grid of square rooms (``room_size``, 5.0,
                stretched to fill the world) separated by thin walls
                (``wall_thickness``, 0.15); every wall between two rooms has a
                door (``door_width``, default 3 robot diameters) at a random
                place; up to ``furniture`` (2) boxes per room, kept at least
                ``2 (robot_radius + margin) + 0.2`` from the walls, so they never
                block a door nor cut a room in two.
``grid``        a random occupancy grid of ``cell_size`` (0.5) cells, each
                blocked with probability ``density`` (0.2; 0-0.5 accepted,
                0.1-0.3 meant), centred in the world; blocked cells are merged
                into few boxes (:func:`apf_mujoco.planning.occupancy.cells_to_boxes`).
``forest``      cylinders of radii drawn from ``radius`` ((0.1, 0.5)), ``density``
                trees per 100 m^2 (20), dart-throwing with a spatial hash: every
                two trees, and every tree and the border, are at least
                ``min_gap`` apart (default ``2 (robot_radius + margin)``, which
                must exceed the robot's diameter), so the forest is passable
                everywhere (free C-space is one component).
``paper_like``  the sparse world of the paper (``apf_mujoco/scenarios/paper_like.yaml``)
                scaled to the size: ``density`` obstacles per 100 m^2 (3.0, as
                the 12 obstacles of the 20 m world), boxes with sides in
                :data:`~apf_mujoco.bench.world_generation.BOX_SIDE` at random yaw
                and cylinders with radii in
                :data:`~apf_mujoco.bench.world_generation.CYLINDER_RADIUS`, half
                each, plus ``u_traps`` U-shaped traps (default one per 400 m^2).
``warehouse``   a hall (walls ``wall_thickness``, 0.3) of shelf rows
                ``shelf_depth`` (1.0) deep, along x or y, with an aisle drawn
                per aisle from ``aisle_width`` (default 1.25-3 robot widths; a
                number or a pair) between every two rows, a cross aisle of
                ``cross_aisle_width`` (default 4 robot widths, the perimeter
                aisle's too) every ``cross_every`` (3) ``shelf_length`` (4.0);
                each run of shelves one box. Cases from aisle to aisle.
``city``        streets (``street_width``, (3, 6)) and blocks (``block_size``,
                (8, 24); smaller in worlds under 72 m) alternating along both
                axes, ``closed`` (0.1) of the inner street segments closed
                where the streets stay connected, ``split`` (0.5) of the blocks
                cut into 2 or 4 buildings by alleys (``alley_width``, 3 robot
                widths), ``kiosks`` (0.5 per street segment) cylinders of
                ``kiosk_radius`` ((0.3, 0.8)) along the building lines.
``cave``        a cellular automaton: cells of at least ``cell_size`` (4 robot
                radii, stretched to fill the world), ``fill`` (0.45) random
                walls, ``steps`` (4) of the 4-5 rule, only the largest free
                region kept; walls merged into boxes as for ``grid``.
``dense_grid``  as ``grid`` with cells one robot diameter and an eighth wide
                (``cell_size``, default ``2.25 robot_radius``) and ``density``
                0.25: one-cell squeezes 0.05 m wide in C-space; more boxes than
                a scenario holds (from about 110 m) raise
                :class:`GenerationError` naming ``cell_size``.

Options every family takes: ``margin`` (0.2), ``separation`` (0.5), ``max_tries``
(20), ``knowledge`` (``"known"``) of the cases, and ``movers`` (0): moving
cylinders (radius :data:`MOVER_RADIUS`, :data:`MOVER_SPEED` m/s, back and forth)
that cross the cases' ways -- the shortest way of case ``i % cases`` -- at a
random point of its middle half, across it from wall to wall: across the
corridor, the door or the gap between trees that the way takes there. They are
drawn from their own random stream, so ``movers`` never changes the static
world or the cases.

Obstacle counts with the default options, measured on seeds 0-2 at 20 / 50 /
100 m (:data:`OBSTACLE_RANGES` gives the documented range per 100 m^2): maze
46-53 / 364-387 / 1542-1597, rooms 43-50 / 276-295 / 1179-1210, grid 219-248 /
1381-1414 / 5595-5679 (density 0.2; 0.3 gives about 7400 at 100 m), forest 80 /
500 / 2000 (``density=50, radius=(0.1, 0.3), min_gap=0.5``: 5000 at 100 m),
paper_like 15 / 93 / 375; at 20 / 50 / 100 / 200 m (seeds 0-4) warehouse
12-13 / 100-104 / 357-375 / 1564-1624, city 7-10 / 23-35 / 53-86 / 227-277,
cave 19-36 / 171-191 / 724-767 / 2879-3027, dense_grid 303-324 / 1967-2017 /
7956-8020 / -- (about 32 000 boxes: too many). Generation, case placement and its connectivity
check included, takes well under a second at 20 m and 0.2-3.5 s at 100 m (grid
the slowest: the free-space polygons of 5600 boxes).

:func:`main` writes one world with
:func:`~apf_mujoco.bench.scenario_writer.write_scenario`::

    python -m apf_mujoco.bench.families --family maze --size 20 --seed 1 --out maze.yaml

One module per family, each with its builder and its ``FAMILY`` record
(:mod:`.maze`, :mod:`.rooms`, :mod:`.grid`, :mod:`.forest`, :mod:`.paper_like`,
:mod:`.warehouse`, :mod:`.city`, :mod:`.cave`, :mod:`.dense_grid`),
registered in :data:`~.registry.REGISTRY`; what a family is in :mod:`.family`,
its options and their checks in :mod:`.options`, the solvable cases in
:mod:`.solvable_cases`, the movers in :mod:`.movers`, the generator in
:mod:`.generator` and the command line in :mod:`.command`.
"""

# The names after "as" are public too (the former module's), left out of __all__ as there.
from apf_mujoco.bench.families.command import build_parser, main
from apf_mujoco.bench.families.command import write_family as write_family
from apf_mujoco.bench.families.generator import family_scenario
from apf_mujoco.bench.families.movers import MAX_MOVERS as MAX_MOVERS
from apf_mujoco.bench.families.movers import MOVER_RADIUS as MOVER_RADIUS
from apf_mujoco.bench.families.movers import MOVER_REACH as MOVER_REACH
from apf_mujoco.bench.families.movers import MOVER_SPEED as MOVER_SPEED
from apf_mujoco.bench.families.options import COMMON_OPTIONS as COMMON_OPTIONS
from apf_mujoco.bench.families.options import MAX_SIZE, MIN_SIZE
from apf_mujoco.bench.families.registry import (
    FAMILIES,
    OBSTACLE_RANGES,
    expected_obstacles,
    family_defaults,
)
from apf_mujoco.bench.world_generation import GenerationError

__all__ = [
    "FAMILIES",
    "MAX_SIZE",
    "MIN_SIZE",
    "OBSTACLE_RANGES",
    "GenerationError",
    "build_parser",
    "expected_obstacles",
    "family_defaults",
    "family_scenario",
    "main",
]
