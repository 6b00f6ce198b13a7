"""Optional dependencies ("extras"): import them with one clear error when missing.

The core install plans and simulates; videos, plots and the benchmarks need
extras (``pip install 'apf-mujoco[video]'`` and so on). Code that needs one
calls :func:`require` at the point of use, never at import time, so the core
never imports an extra.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRAS", "MissingExtraError", "require"]

#: Extra name -> what it enables (README and error messages).
EXTRAS: dict[str, str] = {
    "video": "MP4 videos (imageio-ffmpeg)",
    "plot": "PNG/JPEG/PDF/SVG figures (matplotlib)",
    "bench": "peer planners and the exact optimum (ompl, extremitypathfinder)",
    "rl": "the Gymnasium environment apf_mujoco/OmniNav-v0 (gymnasium)",
    "cluster": "sweeps on a Ray cluster (ray)",
}


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, module: str, extra: str, what: str) -> None:
        self.module = module
        self.extra = extra
        self.what = what
        super().__init__(
            f"{what} needs the Python package {module!r}, which is not installed; "
            f"install the extra: pip install 'apf-mujoco[{extra}]'"
        )

    def __reduce__(self) -> tuple:  # picklable, so it crosses process pools intact
        return (type(self), (self.module, self.extra, self.what))


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``extra``.

    ``what`` says what needed it (``"--video"``, ``"reproduce"``).
    """
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; known: {', '.join(EXTRAS)}")
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(module, extra, what) from None
