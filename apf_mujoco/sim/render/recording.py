"""Episodes recorded as videos: :class:`VideoObserver` renders a frame every
``1/fps`` simulated seconds of an episode into a :class:`VideoWriter`, and
:func:`record_episode` runs one episode with it.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from apf_mujoco.output import check_frame_size
from apf_mujoco.sim.progress import EpisodeProgress
from apf_mujoco.sim.render.camera import _check_camera
from apf_mujoco.sim.render.renderer import EpisodeRenderer
from apf_mujoco.sim.render.video import VideoWriter
from apf_mujoco.sim.scene import Scene

if TYPE_CHECKING:
    from apf_mujoco.planning.scenario import Case, Scenario
    from apf_mujoco.sim.episode import EpisodeResult


class VideoObserver:
    """An episode observer that renders a frame every ``1/fps`` simulated seconds.

    Pass it as ``run_episode(..., observer=VideoObserver(...))``; it overlays
    the plan being followed at each frame (replanning runs show the current
    plan) and names ``planner`` in the frame's text. Close it to finish the file.

    ``progress``: ``False`` shows none; ``None`` (default) or ``True`` show the
    episode's progress on stderr (:class:`~apf_mujoco.sim.progress.EpisodeProgress`:
    a bar on a terminal, a plain line every few seconds otherwise), against its
    expected length (at most ``time_limit``).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        camera: str = "top_down",
        show_rays: bool = False,
        progress: bool | None = None,
        time_limit: float | None = None,
        planner: str | None = None,
    ) -> None:
        _check_camera(camera)
        check_frame_size(width, height)
        self.path = Path(path)
        self.fps = fps
        self.width, self.height, self.camera, self.show_rays = width, height, camera, show_rays
        self.planner = planner
        self._renderer: EpisodeRenderer | None = None
        self._writer = VideoWriter(path, fps)
        self._next = 0.0
        self._plan = None
        self._progress = (
            None
            if progress is False
            else EpisodeProgress(self.path.name, enabled=progress, time_limit=time_limit)
        )

    @property
    def frames(self) -> int:
        return self._writer.frames

    def __call__(self, scene: Scene, plan) -> None:
        if self._progress is not None:
            self._progress(scene, plan)
        if scene.time + 1e-9 < self._next:
            return
        if self._renderer is None:
            self._renderer = EpisodeRenderer(
                scene,
                width=self.width,
                height=self.height,
                camera=self.camera,
                show_rays=self.show_rays,
                planner=self.planner,
            )
        if plan is not self._plan:
            self._plan = plan
            self._renderer.set_plan(plan.path, plan.apf_path)
        self._writer.append(self._renderer.render())
        self._next += 1.0 / self.fps

    def close(self, *, keep: bool = True) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._progress is not None:
            self._progress.close()
            self._progress = None
        self._writer.close(keep=keep)

    def __enter__(self) -> VideoObserver:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)


def record_episode(
    scenario: Scenario,
    case: Case,
    video: str | os.PathLike,
    planner: str = "improved-apf-rs",
    *,
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    camera: str = "top_down",
    show_rays: bool = False,
    progress: bool | None = None,
    **episode_kwargs,
) -> EpisodeResult:
    """Run one episode and write it as an MP4; returns the :class:`EpisodeResult`.

    ``progress`` as for :class:`VideoObserver`; ``episode_kwargs`` go to
    :func:`~apf_mujoco.sim.episode.run_episode` (an ``observer`` among them is
    called beside the video's).
    """
    from apf_mujoco.sim.episode import run_episode
    from apf_mujoco.sim.progress import chain_observers

    extra = episode_kwargs.pop("observer", None)
    with VideoObserver(
        video,
        width=width,
        height=height,
        fps=fps,
        camera=camera,
        show_rays=show_rays,
        progress=progress,
        time_limit=case.time_limit,
        planner=planner,
    ) as obs:
        result = run_episode(
            scenario, case, planner, observer=chain_observers(obs, extra), **episode_kwargs
        )
    return result
