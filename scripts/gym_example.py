"""One episode of the Gymnasium environment apf_mujoco/OmniNav-v0 driven by its expert.

Needs the ``rl`` extra (``pip install 'apf-mujoco[rl]'``). Makes the env with
``gymnasium.make``, drives one episode with :class:`apf_mujoco.envs.ApfPolicy`
(the improved APF-RS controller of ``apf-mujoco run``) and prints the return and
whether the goal was reached::

    python scripts/gym_example.py                                # paper_like, case c3
    python scripts/gym_example.py --scenario dynamic --case partial --reward-type dense
    python scripts/gym_example.py --case c5 --jitter 0.2 --seed 3

Exit status 0 when the goal was reached, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    """Run the expert for one episode; print its return and success."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper_like", help="a packaged name or a file")
    ap.add_argument("--case", default="c3", help="case name (default c3)")
    ap.add_argument("--reward-type", choices=("sparse", "dense"), default="sparse")
    ap.add_argument("--jitter", type=float, default=0.0, help="start/goal jitter (m)")
    ap.add_argument("--seed", type=int, default=0, help="seed of env.reset")
    args = ap.parse_args(argv)

    import gymnasium

    import apf_mujoco.envs  # registers apf_mujoco/OmniNav-v0
    from apf_mujoco.envs import ApfPolicy

    env = gymnasium.make(
        apf_mujoco.envs.ENV_ID,
        scenario=args.scenario,
        case=args.case,
        reward_type=args.reward_type,
        jitter=args.jitter,
    )
    policy = ApfPolicy(env)
    obs, info = env.reset(seed=args.seed)
    episode_return, steps = 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        episode_return += float(reward)
        steps += 1
    env.close()
    print(
        f"{info['scenario']} {info['case']}: return {episode_return:.3f} over {steps} steps "
        f"({info['sim_time']:.2f} s simulated), success {info['is_success']}, "
        f"collision {info['collision']}"
    )
    return 0 if info["is_success"] else 1


if __name__ == "__main__":
    sys.exit(main())
