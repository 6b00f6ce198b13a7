"""The method's mechanisms by name, each of which can be switched off.

The improved APF (paper Section 3.2) and its wall-following (Section 3.3) are a
set of separate remedies for the traditional APF's failures. For ablation
studies -- and for tests that show each remedy is what produces its effect --
any of them can be switched off by name: ``Tuning(without={"tangential_repulsion"})``,
a scenario file's ``tuning: {without: [tangential_repulsion]}`` or the CLI's
``--without tangential_repulsion``. With a mechanism off the planner behaves as
the method would without it; it does not fall back to anything else.

The force kernels read the field mechanisms as a bit mask (:func:`field_mask`).
"""

from __future__ import annotations

from collections.abc import Iterable

#: Every mechanism that can be switched off, with what it is in the paper.
MECHANISMS: dict[str, str] = {
    "saturated_attraction": "attraction of constant size k*d beyond d, eqs. (15)-(16)",
    "repulsion_vanishing": "repulsion near the goal switched off, eqs. (19)-(20)",
    "tangential_repulsion": "repulsion turned to the tangent at vertices and circles, Figs. 5-6",
    "force_test": "local minimum when |F| <= eps, eq. (14)",
    "oscillation_test": "oscillation when the net displacement is small (ours)",
    "progress_test": "stuck when the goal distance stops improving (ours)",
    "shorter_side": "known world: follow the wall on the shorter side, Fig. 7 (off: longer)",
    "leave_memory": "never leave a wall again near an earlier leave point (ours)",
    "visible_sides": "sensed rules (a)-(b): go to the side in sensing range, Fig. 8(a)-(b)",
    "moving_tendency": "sensed rule (c): keep the tendency of the last five moves, Fig. 8(c)-(e)",
    "geodesic_escape": "rules ours, known map: escape along the way to the goal on the map",
    "finer_grid": "rules ours, known map (and a partial world's static map): where the grid "
    "does not connect the stop to the goal but the free space does, the way is searched on "
    "finer grids",
    "geodesic_corridor": "rules ours, known map: the geodesic search keeps to a corridor (speed)",
    "corridor_tube": "rules ours, known map: the corridor is a tube round the coarse way pulled "
    "taut, not every way within the slack (speed)",
    "seen_map_escape": "rules ours, sensed worlds: escape along the way on the map seen so far",
    "seen_map_update": "rules ours, sensed worlds: the way's search is updated where the map "
    "changed, not started over (speed)",
    "moving_prediction": "rules ours, sensed worlds: keep off where moving obstacles will be",
    "moving_clearance": "rules ours, sensed worlds: velocity commands give way to moving obstacles",
    "moving_wedge": "rules ours, unknown worlds: a hit moves where an earlier scan saw free space "
    "between two rays, past the nearest a corner hidden between them could be",
    "seen_clearance": "unknown worlds: velocity commands keep off all that was seen near "
    "the robot (the obstacle memory) and off corners between rays, not only the current hits",
    "walk_back": "rules ours: walk back along the APF run to where the way to the goal is shorter",
    "loop_erasure": "rules ours: erase loops of the APF points before RS",
}

#: Bits of the compiled force kernels (:func:`apf_mujoco.planning.forces.net_force`).
SATURATED_ATTRACTION = 1
REPULSION_VANISHING = 2
TANGENTIAL_REPULSION = 4
#: The improved field with every remedy of Section 3.2.
IMPROVED_FIELD = SATURATED_ATTRACTION | REPULSION_VANISHING | TANGENTIAL_REPULSION

_FIELD_BITS = {
    "saturated_attraction": SATURATED_ATTRACTION,
    "repulsion_vanishing": REPULSION_VANISHING,
    "tangential_repulsion": TANGENTIAL_REPULSION,
}


def unknown_mechanisms(names: Iterable[str]) -> list[str]:
    """The names in ``names`` that are not mechanisms (empty when all are)."""
    return [n for n in names if n not in MECHANISMS]


def field_mask(improved: bool, without: Iterable[str] = ()) -> int:
    """The force kernels' bit mask: 0 for the traditional APF (eqs. (4), (8)),
    :data:`IMPROVED_FIELD` minus the switched-off remedies for the improved one."""
    if not improved:
        return 0
    mask = IMPROVED_FIELD
    for name in without:
        mask &= ~_FIELD_BITS.get(name, 0)
    return mask


__all__ = [
    "IMPROVED_FIELD",
    "MECHANISMS",
    "REPULSION_VANISHING",
    "SATURATED_ATTRACTION",
    "TANGENTIAL_REPULSION",
    "field_mask",
    "unknown_mechanisms",
]
