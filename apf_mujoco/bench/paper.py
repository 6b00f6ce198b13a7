"""What the seed paper evaluates and reports, as :mod:`~apf_mujoco.bench.reproduce` redoes it.

Li, Tamura, Yamashita, Asama (2013): the citation, its means over the static
cases, the planners compared in each experiment and the figures drawn.
"""

from __future__ import annotations

__all__ = [
    "FIGURES",
    "MOVING_PLANNERS",
    "OURS",
    "PAPER",
    "PAPER_CITATION",
    "PARAM_FIGURES",
    "PARAM_PLANNERS",
    "PEER_LABELS",
    "RULES_PLANNERS",
]

PAPER_CITATION = (
    "G. Li, Y. Tamura, A. Yamashita, H. Asama, Effective improved artificial potential "
    "field-based regression search method for autonomous mobile robot path planning, "
    "Int. J. Mechatronics and Automation 3(3), 2013"
)
#: The paper's means over its ten static cases (Figs. 14-15; C++ on its machine).
PAPER: dict[str, dict[str, float]] = {
    "improved-apf": {"length_m": 32.12, "plan_time_ms": 2.1},
    "improved-apf-rs": {"length_m": 20.06, "plan_time_ms": 3.6},
}
OURS: tuple[str, ...] = (
    "apf",
    "improved-apf",
    "improved-apf-rs",
    "bidirectional-apf",
    "bidirectional-apf-rs",
)
PEER_LABELS: dict[str, str] = {"RRTConnect": "RRTConnect+simplify", "RRTstar": "RRT*+simplify"}
#: The planners run under each rule set (``Tuning.rules``) side by side.
RULES_PLANNERS: tuple[str, ...] = ("improved-apf", "improved-apf-rs", "bidirectional-apf-rs")
MOVING_PLANNERS: tuple[str, ...] = ("improved-apf", "improved-apf-rs")
PARAM_PLANNERS: tuple[str, ...] = ("improved-apf", "improved-apf-rs")
PARAM_FIGURES: dict[str, str] = {
    "k": "fig22_k.png",
    "eta": "fig23_eta.png",
    "rho0": "fig24_rho0.png",
}
FIGURES: tuple[str, ...] = (
    "fig13_paths.png",
    "fig14_path_length.png",
    "fig15_plan_time.png",
    "fig17_time_steps.png",
    *PARAM_FIGURES.values(),
    "fig25_bidirectional_length.png",
    "fig26_bidirectional_time.png",
)
