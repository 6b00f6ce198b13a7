"""A map as cells, :class:`GridMap` (row 0 at the top, as in the image or the text),
and where a cell's centre is in the world (the map's lower-left corner at (0, 0))."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class GridMap:
    """A map as cells: ``occupied[row, col]``, row 0 the top row.

    ``cell_size`` is the map's own (ROS ``resolution``; 1.0 for MovingAI);
    ``origin`` the ROS pose ``(x, y, yaw)`` of the lower-left corner (zeros for
    MovingAI); ``unknown`` the number of unknown cells, made ``unknown_as``
    (``"occupied"`` or ``"free"``) in ``occupied``; ``files`` every file read.
    """

    occupied: np.ndarray
    cell_size: float
    source: str
    kind: str
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    unknown: int = 0
    unknown_as: str = "occupied"
    files: tuple[str, ...] = ()

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.occupied.shape
        return int(rows), int(cols)


def cell_center(col: int, row: int, rows: int, cell_size: float) -> tuple[float, float]:
    """World point of the centre of cell ``(col, row)`` (row 0 the top row) of a map of
    ``rows`` rows with its lower-left corner at (0, 0)."""
    return ((col + 0.5) * cell_size, (rows - row - 0.5) * cell_size)
