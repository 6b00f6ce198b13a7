"""The robot's least gap to the scene's obstacle geoms, from the geoms near it.

The episode checks the robot's clearance every physics step while it is near
something (:meth:`~apf_mujoco.sim.scene.Scene.min_clearance`). Measured over
every geom that costs time in proportion to the map (5660 boxes: 0.3 ms a
step, more than the physics). :class:`NearestGap` measures only the geoms
that can be the nearest, and gives exactly the least gap over all of them:

* the geoms' axis-aligned bounding boxes (their rounding included) are fixed
  for the static ones; a point's distance to a geom is at least its distance
  to that box;
* at an *anchor* position the static geoms whose box lies within ``L + 2 R``
  are the candidates (``L``: the least box distance there; ``R``:
  :data:`REACH`), with every moving geom;
* from a position within ``R`` of the anchor, every other geom is farther than
  ``L + R``: when the least gap of the candidates is below that less the robot
  radius, it is the least gap of all; otherwise (or farther from the anchor)
  the anchor is made anew there, and if the candidates still cannot tell,
  every geom is measured.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: How far (m) the robot may move from the anchor before the candidates are chosen anew.
REACH = 0.5


class NearestGap:
    """The least gap to the geoms of ``centre``, ``axes``, ``half``, ``rounding``
    (the scene's clearance rows; ``moving``: the rows that move, always measured),
    given ``gaps(rows, xy)``: the exact gaps of those rows at ``xy``."""

    def __init__(
        self,
        centre: np.ndarray,
        axes: np.ndarray,
        half: np.ndarray,
        rounding: np.ndarray,
        moving: np.ndarray,
        radius: float,
        gaps: Callable[[np.ndarray, np.ndarray], np.ndarray],
    ) -> None:
        n = len(centre)
        ext = np.abs(axes) @ half[:, :, None]  # (n, 2, 1): the rotated box's half extents
        ext = ext[:, :, 0] + rounding[:, None]
        self._lo, self._hi = centre - ext, centre + ext
        static = np.ones(n, dtype=bool)
        static[moving] = False
        self._static = np.flatnonzero(static)
        self._moving = np.asarray(moving, dtype=np.int64)
        self._radius = float(radius)
        self._gaps = gaps
        self._all = np.arange(n)
        self._anchor: np.ndarray | None = None
        self._rows = self._all
        self._beyond = -np.inf  # the others are at least this far from the anchor (m)
        #: How often every geom was measured (for the tests).
        self.full_measures = 0

    def _box_distance(self, xy: np.ndarray) -> np.ndarray:
        rows = self._static
        d = np.maximum(np.maximum(self._lo[rows] - xy, xy - self._hi[rows]), 0.0)
        return np.hypot(d[:, 0], d[:, 1])

    def _anchor_at(self, xy: np.ndarray) -> None:
        lb = self._box_distance(xy)
        least = float(lb.min()) if len(lb) else np.inf
        self._rows = np.concatenate([self._static[lb <= least + 2.0 * REACH], self._moving])
        self._beyond = least + 2.0 * REACH
        self._anchor = xy.copy()

    def least(self, xy: np.ndarray) -> float:
        """The least gap (m) from the robot at ``xy`` to any geom (< 0: overlap)."""
        xy = np.asarray(xy, dtype=np.float64)
        moved = np.inf if self._anchor is None else float(np.hypot(*(xy - self._anchor)))
        for anew in (moved > REACH, True):
            if anew:
                self._anchor_at(xy)
                moved = 0.0
            if len(self._rows):
                best = float(np.min(self._gaps(self._rows, xy)))
                if best <= self._beyond - moved - self._radius:
                    return best
            if moved == 0.0:  # anchored here: the candidates cannot tell
                break
        self.full_measures += 1
        return float(np.min(self._gaps(self._all, xy)))
