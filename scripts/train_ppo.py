"""Train PPO (stable-baselines3) on a packaged scenario case of ``apf_mujoco/OmniNav-v0``,
from a behaviour-cloned start (the expert :class:`apf_mujoco.envs.ApfPolicy`), and
compare its success rate with the clone's and the expert's on the same episodes.

Needs the ``rl-train`` extra (stable-baselines3, which brings PyTorch) and ``plot``
(matplotlib)::

    pip install -e '.[rl-train,plot]'
    python scripts/train_ppo.py --scenario paper_like --case c3 --timesteps 100000 \\
        --out results/ppo

Writes to ``--out``: ``learning_curve.png`` (training episodes' return and success
against time steps), ``monitor.csv`` (SB3's episode log), ``success.json`` (success
rates on ``--eval-episodes`` episodes with the same seeds: of the cloned policy before
any PPO step, of the trained policy, both deterministic, and of ApfPolicy) and
``model.zip``.

The steps, in order:

1. **Behaviour cloning** (``--bc-steps``, 0: none): ApfPolicy drives
   ``--bc-episodes`` episodes with Gaussian noise of std ``--bc-noise`` added to the
   actions it executes, and every visited state is labelled with its clean action
   (DART, Laskey et al. 2017: the clone sees the expert correct its own drift, which
   clean demonstrations never show); the policy's Gaussian log-likelihood of the labels
   is maximised for ``--bc-steps`` minibatch steps.
2. The clone's exploration noise is set to ``exp(--log-std)`` (``keep``: what cloning
   fitted).
3. **Critic warm-up** (``--critic-warmup`` time steps): PPO with the actor frozen, so
   the value function fits the clone's returns before the first policy update (a
   random critic's advantages are noise, and the first updates then undo the clone).
4. **PPO** for ``--timesteps`` time steps (``--learning-rate``, ``--clip-range``,
   ``--n-steps``, ``--n-epochs``; SB3's defaults otherwise).

The policy sees :class:`ScaledObservation`: the env's observation as one float32
vector of numbers near [-1, 1] (position and goal over the world size, the goal
relative to the robot, heading as cos/sin, velocity over the top speed, ray readings
over the sensing range) and the goal direction, shrinking linearly to 0 within
``NEAR_GOAL`` (1 m) of the goal. Starts and goals are jittered by ``--jitter`` m, so the
episodes differ. PyTorch is kept to one thread (``--threads``).

Rendering in the same process as PyTorch: make the first frame after PyTorch has
made its first optimiser (Mesa's llvmpipe, behind EGL and OSMesa, and the triton
that PyTorch's wheels bring clash otherwise). This script renders nothing.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from apf_mujoco.bench._cli import int_at_least

#: Within this distance (m) of the goal the observation's goal direction shrinks to 0
#: with the distance (the last decimetres, a few thousandths of the world size, stay
#: visible to the policy).
NEAR_GOAL = 1.0
#: Seeds of the episodes: expert demonstrations, evaluation.
BC_SEED0, EVAL_SEED0 = 10_000, 100_000


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _metres(text: str) -> float:
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be a finite number of metres >= 0, got {text}")
    return value


def _noise(text: str) -> float:
    value = _number(text)
    if not 0.0 <= value <= 2.0:
        raise argparse.ArgumentTypeError(f"must be a number in [0, 2], got {text}")
    return value


def _learning_rate(text: str) -> float:
    value = _number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text}")
    return value


def _clip_range(text: str) -> float:
    value = _number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text}")
    return value


def _log_std(text: str) -> float | None:
    if text == "keep":
        return None
    value = _number(text)
    if not -5.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be 'keep' or a number in [-5, 1], got {text}")
    return value


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (see the module's docstring)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="paper_like", help="packaged scenario or file")
    p.add_argument("--case", default="c3", help="the case to train on")
    p.add_argument(
        "--timesteps", type=int_at_least(1), default=100_000, help="PPO time steps (after warm-up)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of PPO and of the episodes")
    p.add_argument(
        "--bc-steps",
        type=int_at_least(0),
        default=10_000,
        help="minibatch steps of behaviour cloning from ApfPolicy before PPO (0: none)",
    )
    p.add_argument(
        "--bc-episodes", type=int_at_least(1), default=100, help="expert episodes to clone"
    )
    p.add_argument(
        "--bc-noise",
        type=_noise,
        default=0.5,
        help="std of the noise added to the expert's executed actions while cloning (DART)",
    )
    p.add_argument(
        "--log-std",
        type=_log_std,
        default=-2.0,
        help="log std of the policy's actions after cloning ('keep': the fitted one)",
    )
    p.add_argument(
        "--critic-warmup",
        type=int_at_least(0),
        default=10_000,
        help="time steps of PPO with the actor frozen, before --timesteps (0: none)",
    )
    p.add_argument("--learning-rate", type=_learning_rate, default=3e-5, help="PPO's Adam rate")
    p.add_argument("--clip-range", type=_clip_range, default=0.1, help="PPO's clip range")
    p.add_argument("--n-steps", type=int_at_least(2), default=2048, help="steps per PPO rollout")
    p.add_argument("--n-epochs", type=int_at_least(1), default=10, help="PPO epochs per rollout")
    p.add_argument("--eval-episodes", type=int_at_least(1), default=20, help="episodes compared")
    p.add_argument("--jitter", type=_metres, default=0.5, help="start/goal jitter (m)")
    p.add_argument("--reward", default="shaped", choices=("sparse", "dense", "shaped"))
    p.add_argument("--threads", type=int_at_least(1), default=1, help="PyTorch threads")
    p.add_argument("--out", type=Path, default=Path("results/ppo"), help="output folder")
    return p.parse_args(argv)


def _scaled_wrapper() -> type:
    import gymnasium

    class ScaledObservation(gymnasium.ObservationWrapper):
        """The observation as one float32 vector near [-1, 1]; :attr:`raw` is the
        env's own (for :class:`~apf_mujoco.envs.ApfPolicy`)."""

        def __init__(self, env: Any) -> None:
            super().__init__(env)
            base = env.unwrapped
            self._size = np.asarray(base.scenario.world_size, dtype=np.float64)
            self._speed, self._range = base.max_speed, base.sensing_range
            n = 12 + base.n_rays
            self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (n,), np.float32)
            self.raw: dict[str, np.ndarray] | None = None

        def observation(self, observation: dict[str, np.ndarray]) -> np.ndarray:
            self.raw = observation
            v = observation["observation"].astype(np.float64)
            xy, goal = v[:2], observation["desired_goal"].astype(np.float64)
            to_goal = goal - xy
            parts = [
                xy / self._size,
                [math.cos(v[2]), math.sin(v[2])],
                v[3:5] / self._speed,
                to_goal / self._size,
                to_goal / max(float(np.hypot(*to_goal)), NEAR_GOAL),
                goal / self._size,
                v[5:] / self._range,
            ]
            return np.concatenate(parts).astype(np.float32)

    return ScaledObservation


def make_env(args: argparse.Namespace, seed: int) -> Any:
    """The env of the training (or evaluation) episodes, observation scaled."""
    import gymnasium

    import apf_mujoco.envs  # noqa: F401  (registers the id)

    env = gymnasium.make(
        "apf_mujoco/OmniNav-v0",
        scenario=args.scenario,
        case=args.case,
        reward_type=args.reward,
        jitter=args.jitter,
    )
    env = _scaled_wrapper()(env)
    env.reset(seed=seed)
    return env


def expert_episode(
    env: Any, seed: int, noise: float = 0.0, rng: np.random.Generator | None = None
) -> tuple[list[np.ndarray], list[np.ndarray], bool]:
    """One episode of ApfPolicy: the scaled observations, its actions, and success.
    With ``noise`` > 0 the env executes the action plus Gaussian noise of that std
    (clipped to the action box), and the clean action is recorded (DART)."""
    from apf_mujoco.envs import ApfPolicy

    policy = ApfPolicy(env.unwrapped)
    rng = rng if rng is not None else np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    observations, actions = [], []
    while True:
        action = policy(env.raw).astype(np.float32)
        observations.append(obs)
        actions.append(action)
        executed = action
        if noise > 0.0:
            executed = np.clip(action + rng.normal(0.0, noise, action.shape), -1.0, 1.0)
        obs, _, terminated, truncated, info = env.step(executed.astype(np.float32))
        if terminated or truncated:
            return observations, actions, bool(info["is_success"])


def behaviour_cloning(model: Any, env: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Fit the PPO policy to ApfPolicy's actions (Gaussian log-likelihood) on
    ``--bc-episodes`` expert episodes driven with ``--bc-noise``, for ``--bc-steps``
    minibatch steps."""
    import torch

    rng = np.random.default_rng(args.seed)
    obs_list, act_list, wins = [], [], 0
    for k in range(args.bc_episodes):
        seed = BC_SEED0 + args.seed * 1000 + k
        o, a, ok = expert_episode(env, seed, args.bc_noise, rng)
        obs_list += o
        act_list += a
        wins += ok
    obs = torch.as_tensor(np.array(obs_list), device=model.device)
    act = torch.as_tensor(np.array(act_list), device=model.device)
    policy = model.policy
    optimiser = torch.optim.Adam(policy.parameters(), lr=1e-3)
    loss = torch.zeros(())
    for _ in range(args.bc_steps):
        idx = torch.as_tensor(rng.integers(len(obs), size=256), device=model.device)
        dist = policy.get_distribution(obs[idx])
        loss = -dist.log_prob(act[idx]).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    optimiser.zero_grad()
    return {
        "expert_transitions": len(obs),
        "expert_success_with_noise": wins / args.bc_episodes,
        "noise": args.bc_noise,
        "final_loss": float(loss.detach()),
        "fitted_log_std": [round(float(v), 3) for v in policy.log_std.detach().cpu()],
    }


def _actor_parameters(policy: Any) -> list[Any]:
    """The parameters of the actor of SB3's ActorCriticPolicy (not the critic's)."""
    return [
        *policy.mlp_extractor.policy_net.parameters(),
        *policy.action_net.parameters(),
        policy.log_std,
    ]


def warm_up_critic(model: Any, timesteps: int) -> None:
    """``timesteps`` of PPO with the actor (and its std) frozen: only the critic learns,
    on the returns of the policy as it is."""
    actor = _actor_parameters(model.policy)
    for p in actor:
        p.requires_grad_(False)
    try:
        model.learn(total_timesteps=timesteps)
    finally:
        for p in actor:
            p.requires_grad_(True)


def set_log_std(policy: Any, value: float) -> None:
    """The Gaussian policy's exploration noise: ``log_std`` = ``value`` on every axis."""
    import torch

    with torch.no_grad():
        policy.log_std.fill_(value)


def success_rates(
    policies: dict[str, Callable[[Any], Callable[[np.ndarray], np.ndarray]]],
    args: argparse.Namespace,
) -> dict[str, Any]:
    """Success of each policy on the same ``--eval-episodes`` episodes (the same
    seeds: the same jittered starts and goals). ``policies[name](env)`` makes the
    policy of one episode: ``action = policy(scaled observation)``."""
    env = make_env(args, seed=0)
    seeds = [EVAL_SEED0 + k for k in range(args.eval_episodes)]
    results: dict[str, list[bool]] = {name: [] for name in policies}
    for seed in seeds:
        for name, make in policies.items():
            obs, _ = env.reset(seed=seed)
            policy = make(env)
            while True:
                obs, _, terminated, truncated, info = env.step(policy(obs))
                if terminated or truncated:
                    results[name].append(bool(info["is_success"]))
                    break
    env.close()
    return {
        "episodes": len(seeds),
        "seeds": seeds,
        **{f"{name}_success_rate": float(np.mean(v)) for name, v in results.items()},
        **{f"{name}_successes": v for name, v in results.items()},
    }


def deterministic(model: Any) -> Callable[[Any], Callable[[np.ndarray], np.ndarray]]:
    """The model's deterministic policy (the Gaussian's mean), for :func:`success_rates`."""
    return lambda env: lambda obs: model.predict(obs, deterministic=True)[0]


def apf_policy(env: Any) -> Callable[[np.ndarray], np.ndarray]:
    """ApfPolicy on ``env``'s raw observation, for :func:`success_rates`."""
    from apf_mujoco.envs import ApfPolicy

    expert = ApfPolicy(env.unwrapped)
    return lambda obs: expert(env.raw).astype(np.float32)


def plot_learning_curve(
    monitor_csv: Path,
    png: Path,
    title: str,
    warmup: int = 0,
    levels: dict[str, float] | None = None,
) -> None:
    """Training episodes' return and success (moving averages) against time steps;
    a dotted line where the critic's warm-up ends, dashed ones at ``levels`` (success
    rates on the evaluation episodes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(monitor_csv, newline="") as f:
        next(f)  # SB3's JSON header line
        episodes = list(csv.DictReader(f))
    rows = np.array(
        [(float(e["r"]), float(e["l"]), e["is_success"] == "True") for e in episodes],
        dtype=[("r", float), ("l", float), ("is_success", float)],
    )
    steps = np.cumsum(rows["l"])
    window = max(1, min(50, len(rows) // 10)) if len(rows) else 1
    kernel = np.ones(window) / window

    def smooth(v: np.ndarray) -> np.ndarray:
        return np.convolve(v, kernel, mode="valid")

    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True, dpi=80)
    ax_r.plot(steps, rows["r"], ".", ms=2, alpha=0.3, color="tab:blue")
    if len(rows):
        ax_r.plot(steps[window - 1 :], smooth(rows["r"]), color="tab:blue")
        ax_s.plot(
            steps[window - 1 :],
            smooth(rows["is_success"].astype(float)),
            color="g",
            label="training episodes",
        )
    colours = ("tab:orange", "tab:red", "k")
    for (name, level), colour in zip((levels or {}).items(), colours, strict=False):
        ax_s.axhline(level, ls="--", lw=1, color=colour, label=f"{name} (eval) {level:.2f}")
    for ax in (ax_r, ax_s):
        if warmup:
            ax.axvline(warmup, ls=":", color="grey")
        ax.grid(alpha=0.3)
    if warmup:
        ax_r.text(warmup, ax_r.get_ylim()[1], " critic warm-up | PPO", va="top", fontsize=7)
    ax_r.set_ylabel("episode return")
    ax_s.set_ylabel(f"success ({window}-episode mean)")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_xlabel("time steps")
    ax_s.legend(fontsize=7, loc="lower right")
    ax_r.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Clone, evaluate the clone, warm the critic up, train, compare, plot; print the
    success rates."""
    args = parse_args(argv)
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.monitor import Monitor
    except ImportError as e:
        print(
            f"train_ppo: needs the rl-train extra: pip install 'apf-mujoco[rl-train,plot]' ({e})",
            file=sys.stderr,
        )
        return 2
    torch.set_num_threads(args.threads)
    t_start = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    monitor_csv = args.out / "monitor.csv"
    env = Monitor(make_env(args, args.seed), str(monitor_csv), info_keywords=("is_success",))
    n_steps = min(args.n_steps, max(64, args.timesteps))  # a short run still updates once
    model = PPO(
        "MlpPolicy",
        env,
        seed=args.seed,
        n_steps=n_steps,
        batch_size=min(256, n_steps),
        n_epochs=args.n_epochs,
        learning_rate=args.learning_rate,
        clip_range=args.clip_range,
        verbose=0,
    )
    t0 = time.perf_counter()
    bc = behaviour_cloning(model, env.env, args) if args.bc_steps else None
    bc_s = time.perf_counter() - t0
    if bc is not None and args.log_std is not None:
        set_log_std(model.policy, args.log_std)
    # The clone (or the untrained policy) before any PPO step, on the evaluation episodes.
    before = success_rates({"bc": deterministic(model)}, args)
    t1 = time.perf_counter()
    if args.critic_warmup:
        warm_up_critic(model, args.critic_warmup)
    model.learn(total_timesteps=args.timesteps, reset_num_timesteps=not args.critic_warmup)
    ppo_s = time.perf_counter() - t1
    model.save(args.out / "model.zip")
    env.close()
    after = success_rates({"ppo": deterministic(model), "apf_policy": apf_policy}, args)
    rates = {
        **after,
        "bc_success_rate": before["bc_success_rate"],
        "bc_successes": before["bc_successes"],
    }
    title = (
        f"PPO on {args.scenario}/{args.case} (jitter {args.jitter:g} m, {args.reward} reward"
        + (f", BC {args.bc_steps} steps)" if args.bc_steps else ")")
    )
    levels = {
        "BC" if args.bc_steps else "untrained": rates["bc_success_rate"],
        "PPO": rates["ppo_success_rate"],
        "ApfPolicy": rates["apf_policy_success_rate"],
    }
    plot_learning_curve(
        monitor_csv, args.out / "learning_curve.png", title, args.critic_warmup, levels
    )
    report = {
        "scenario": args.scenario,
        "case": args.case,
        "timesteps": args.timesteps,
        "critic_warmup": args.critic_warmup,
        "seed": args.seed,
        "jitter": args.jitter,
        "reward": args.reward,
        "bc_steps": args.bc_steps,
        "bc_episodes": args.bc_episodes,
        "log_std": args.log_std,
        "learning_rate": args.learning_rate,
        "clip_range": args.clip_range,
        "n_steps": n_steps,
        "n_epochs": args.n_epochs,
        "behaviour_cloning": bc,
        "bc_seconds": round(bc_s, 1),
        "train_seconds": round(ppo_s, 1),
        "wall_seconds": round(time.perf_counter() - t_start, 1),
        **rates,
    }
    (args.out / "success.json").write_text(json.dumps(report, indent=2) + "\n")
    print(
        f"success on {rates['episodes']} episodes: BC {rates['bc_success_rate']:.2f}, "
        f"PPO {rates['ppo_success_rate']:.2f}, ApfPolicy {rates['apf_policy_success_rate']:.2f} "
        f"(cloning {bc_s:.0f} s, warm-up + PPO {ppo_s:.0f} s, "
        f"{report['wall_seconds']:.0f} s in all); {args.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
