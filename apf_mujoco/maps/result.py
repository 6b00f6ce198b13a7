"""What :func:`~apf_mujoco.maps.importing.import_map` made, :class:`ImportResult`,
and how it is told: a one-line summary and the comment at the head of the written
scenario YAML (where the world's (0, 0) is in the ROS map frame, and whether the
scenario records it as ``world.origin``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apf_mujoco.maps.grid import GridMap
from apf_mujoco.planning.scenario import Scenario


@dataclass(frozen=True, eq=False)
class ImportResult:
    """What :func:`import_map` made: the scenario and how it was made."""

    scenario: Scenario
    grid: GridMap
    cell_size: float
    boxes: int
    skipped: tuple[int, ...] = ()  # .scen lines of the pairs skipped
    skip_reason: str = ""
    files: tuple[str, ...] = ()
    #: ``world.origin`` written (a ROS map's map frame), or None (see ``origin_note``).
    origin: tuple[float, float] | None = None
    #: Why a ROS map's ``world.origin`` was not written ('' when it was).
    origin_note: str = ""

    @property
    def cells(self) -> int:
        """Occupied cells of the map."""
        return int(np.count_nonzero(self.grid.occupied))

    def origin_text(self) -> str:
        """Where the world's (0, 0) is in the ROS map frame, and whether the scenario
        records it as ``world.origin`` ('' for MovingAI)."""
        if self.grid.kind != "ros":
            return ""
        x, y, yaw = self.grid.origin
        text = f"the world's (0, 0) is the ROS map origin ({x:g}, {y:g}, yaw {yaw:g})"
        if self.origin is not None:
            return f"{text}, recorded as world.origin [{x:g}, {y:g}] (--frame map)"
        return f"{text}; world.origin not written: {self.origin_note}"

    def _unknown_text(self) -> str:
        n = self.grid.unknown
        if not n:
            return ""
        if self.grid.unknown_as == "occupied":
            return f", {n} of them unknown"
        return f"; {n} unknown made free"

    def summary(self) -> str:
        """One line: cells, boxes, cases, skipped pairs, world size (and the ROS origin)."""
        rows, cols = self.grid.shape
        w, h = self.scenario.world_size
        n = len(self.scenario.cases)
        parts = [
            f"{cols} x {rows} cells ({self.cells} occupied{self._unknown_text()}) "
            f"-> {_count(self.boxes, 'box', 'boxes')}",
            _count(n, "case", "cases"),
        ]
        if self.skipped:
            parts.append(
                f"{_count(len(self.skipped), 'scen pair', 'scen pairs')} skipped "
                f"({self.skip_reason}; first at line {self.skipped[0]})"
            )
        parts.append(f"world {w:g} x {h:g} m (cells of {self.cell_size:g} m)")
        if self.origin_text():
            parts.append(self.origin_text())
        return "; ".join(parts)

    def header(self) -> str:
        """The comment written at the head of the scenario YAML."""
        rows, cols = self.grid.shape
        kind = "a ROS map_server map" if self.grid.kind == "ros" else "a MovingAI map"
        lines = [
            f"imported by apf-mujoco import-map from {kind}: {Path(self.grid.source).name}",
            f"{cols} x {rows} cells of {self.cell_size:g} m, {self.cells} occupied "
            f"-> {_count(self.boxes, 'box', 'boxes')}; the map's lower-left corner is the "
            "world's (0, 0)",
        ]
        if self.grid.kind == "ros":
            x, y, yaw = self.grid.origin
            scale = self.grid.cell_size / self.cell_size
            u, v = ("u", "v") if scale == 1.0 else (f"{scale:g} u", f"{scale:g} v")
            if yaw == 0.0:
                frame = f"({x:g} + {u}, {y:g} + {v})"
            else:
                frame = (
                    f"({x:g} + {u} cos({yaw:g}) - {v} sin({yaw:g}), "
                    f"{y:g} + {u} sin({yaw:g}) + {v} cos({yaw:g}))"
                )
            lines.append(
                f"ROS map origin ({x:g}, {y:g}, yaw {yaw:g}): world (u, v) is {frame} "
                "in the map frame"
            )
            if self.origin is None:
                lines.append(f"world.origin not written: {self.origin_note}")
        return "\n".join(lines)


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"
