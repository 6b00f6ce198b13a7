"""How the overlays look: their colours, heights above the floor and sizes in
pixels, the most segments drawn per path, :class:`OverlayStyle` (those sizes in
metres for one frame) and the :data:`LEGEND` that names the colours.

Sizes are pixels of the frame (:data:`OVERLAY_PIXELS`, for a frame 480 pixels
high, scaled with its height), so a 100 m world shows them as clearly as a 5 m
one: at 640x480 the robot marker is at least 14 px across (17 px with its rim),
the target 18 px, the RS line 6 px wide.
"""

from __future__ import annotations

from dataclasses import dataclass

from apf_mujoco.sim.scene import TARGET_MARKER_RADIUS

RS_RGBA = (0.9, 0.0, 0.0, 1.0)
APF_RGBA = (0.0, 0.2, 0.95, 1.0)
DRIVEN_RGBA = (1.0, 0.55, 0.0, 1.0)
TRAIL_RGBA = (0.55, 0.85, 0.3, 1.0)
RAY_RGBA = (0.0, 0.75, 0.85, 0.6)
HIT_RGBA = (0.0, 0.5, 0.65, 1.0)
ROBOT_RGBA = (1.0, 0.0, 1.0, 1.0)
TARGET_RGBA = (0.1, 0.8, 0.2, 1.0)
#: Rims of the robot and target markers, and the robot's heading bar.
OUTLINE_RGBA = (0.05, 0.05, 0.05, 1.0)

#: Heights (m) of the overlays. Seen from above, a higher one covers a lower one:
#: the paths lie on the floor (the target disc of the scene, z < 0.01, below them),
#: the target marker over every path, the robot marker just above the robot
#: (whose top is at 0.26 m) and below the obstacles' tops (0.5 m).
OVERLAY_HEIGHTS = {
    "rs": 0.015,
    "apf": 0.02,
    "trail": 0.025,
    "driven": 0.03,
    "ray": 0.035,
    "hit": 0.04,
    "target_rim": 0.05,
    "target": 0.055,
    "robot_rim": 0.29,
    "robot": 0.30,
    "heading": 0.31,
}
#: Height of the APF points (the overlays lie between 0.015 and 0.06 m, the robot marker at 0.3).
OVERLAY_Z = OVERLAY_HEIGHTS["apf"]
#: Overlay sizes in pixels of a frame 480 pixels high (scaled with the frame's height):
#: half widths of the lines, radii of the markers (``rim``: added for the dark rim).
OVERLAY_PIXELS = {
    "rs": 3.0,
    "apf": 1.6,
    "trail": 1.2,
    "driven": 1.3,
    "ray": 0.7,
    "hit": 2.0,
    "target": 9.0,
    "robot": 7.0,
    "rim": 1.5,
    "heading": 1.4,
}
#: Most segments drawn per path (longer ones are thinned, their ends kept).
MAX_SEGMENTS = {"rs": 200, "apf": 200, "trail": 150, "driven": 300}


@dataclass(frozen=True)
class OverlayStyle:
    """Sizes (m) of the overlays: half widths of the lines, radii of the markers."""

    rs: float
    apf: float
    trail: float
    driven: float
    ray: float
    hit: float
    target: float
    robot: float
    rim: float
    heading: float

    @classmethod
    def for_frame(
        cls, metres_per_pixel: float, frame_height: int, robot_radius: float
    ) -> OverlayStyle:
        """The :data:`OVERLAY_PIXELS` sizes in a frame ``frame_height`` pixels high
        whose pixels span ``metres_per_pixel``; markers never smaller than what
        they mark (the robot disc, the scene's target disc), lines at least a pixel
        wide."""
        k = frame_height / 480.0
        m = {n: max(px * k, 0.6) * metres_per_pixel for n, px in OVERLAY_PIXELS.items()}
        m["robot"] = max(m["robot"], robot_radius)
        m["target"] = max(m["target"], TARGET_MARKER_RADIUS)
        return cls(**m)


#: Legend key -> (label, colour, swatch: "line" or "disc", OVERLAY_PIXELS size name).
LEGEND = {
    "rs": ("planned path (RS)", RS_RGBA, "line", "rs"),
    "apf": ("APF points", APF_RGBA, "line", "apf"),
    "driven": ("driven path", DRIVEN_RGBA, "line", "driven"),
    "trail": ("target trail", TRAIL_RGBA, "line", "trail"),
    "rays": ("rays and hits", RAY_RGBA, "line", "ray"),
    "robot": ("robot, heading", ROBOT_RGBA, "disc", "robot"),
    "target": ("target", TARGET_RGBA, "disc", "target"),
}
