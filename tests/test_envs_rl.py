"""``apf_mujoco/OmniNav-v0`` for RL libraries: float32 spaces, the ``shaped`` reward
(progress along the geodesic, a collision penalty, a goal bonus), the validated
reward arguments, and ``max_episode_steps`` from the case's time limit.
"""

from __future__ import annotations

import math
import warnings

import pytest

gymnasium = pytest.importorskip("gymnasium")

import numpy as np  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from apf_mujoco.envs import ENV_ID, ApfPolicy, OmniNavEnv, max_episode_steps  # noqa: E402
from apf_mujoco.planning.scenario import scenario_from_dict  # noqa: E402


def _wall_world(time_limit: float = 60.0, start=(1.0, 2.0)):
    """A 6 x 4 m world with a wall across the middle, open at its top: the geodesic
    from the left to the right goes up and round it."""
    return scenario_from_dict(
        {
            "format": 1,
            "name": "wall-world",
            "world": {"size": [6.0, 4.0]},
            "sensing": {"rays": 36, "range": 3.0},
            "obstacles": [{"type": "box", "center": [3.0, 1.5], "size": [0.4, 3.0]}],
            "cases": [
                {"name": "c", "start": list(start), "goal": [5.0, 2.0], "time_limit": time_limit}
            ],
        }
    )


def test_spaces_and_observations_are_float32_and_pass_gymnasiums_checker():
    env = gymnasium.make(ENV_ID, case="c3", reward_type="shaped")
    try:
        for space in (*env.observation_space.spaces.values(), env.action_space):
            assert space.dtype == np.float32
        obs, _ = env.reset(seed=0)
        assert all(v.dtype == np.float32 for v in obs.values())
        obs, *_ = env.step(env.action_space.sample())
        assert obs in env.observation_space
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        messages = {str(w.message) for w in caught}
        assert all("infinity" in m for m in messages), messages  # unbounded pose, as PointMaze
    finally:
        env.close()


def test_sb3_check_env_gives_no_warning():
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    for reward_type in ("sparse", "dense", "shaped"):
        env = OmniNavEnv("paper_like", "c3", reward_type=reward_type)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sb3_env_checker.check_env(env, warn=True)
        assert [str(w.message) for w in caught] == [], reward_type


def test_shaped_reward_is_the_progress_along_the_geodesic_round_a_wall():
    env = OmniNavEnv(_wall_world(), "c", reward_type="shaped")
    _, info = env.reset()
    start_geodesic = info["geodesic_distance"]
    assert start_geodesic > math.dist((1.0, 2.0), (5.0, 2.0)) + 0.5  # round the wall
    # straight right, at the wall: the straight-line distance falls, the way does not
    # get shorter by as much; up towards the opening: positive although the
    # straight-line distance grows
    up = [env.step(np.array([0.0, 1.0]))[1] for _ in range(10)]
    assert all(r > 0 for r in up[2:])  # after the robot has sped up
    assert math.dist(env.scene.robot_xy(), (5.0, 2.0)) > 4.0  # farther in a straight line
    _, reward, *_, info = env.step(np.array([0.0, 1.0]))
    assert reward > 0
    assert np.isclose(sum(up) + reward, start_geodesic - info["geodesic_distance"], atol=1e-9)


def test_shaped_reward_penalises_a_collision_and_rewards_the_goal():
    env = OmniNavEnv(_wall_world(start=(2.0, 1.0)), "c", reward_type="shaped")
    env.reset()
    for _ in range(40):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        if terminated:
            break
    assert terminated and info["collision"] and not truncated
    assert reward < -env.collision_penalty + 0.2  # the penalty, minus a step's progress

    env = gymnasium.make(ENV_ID, case="c3", reward_type="shaped", goal_bonus=5.0)
    policy = ApfPolicy(env)
    obs, info = env.reset(seed=0)
    start, ret = info["geodesic_distance"], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        ret += reward
        if terminated or truncated:
            break
    assert info["is_success"] and reward > 5.0
    # the return is the geodesic distance covered plus the bonus
    assert ret == pytest.approx(start - info["geodesic_distance"] + 5.0, abs=1e-6)


def test_pointmaze_rewards_are_unchanged_and_shaped_compute_reward_reads_the_info():
    dense = OmniNavEnv("paper_like", "c1", reward_type="dense")
    np.testing.assert_allclose(
        dense.compute_reward(np.zeros((1, 2)), np.array([[3.0, 4.0]]), {}), [math.exp(-5.0)]
    )
    shaped = OmniNavEnv("paper_like", "c1", reward_type="shaped")
    obs, _ = shaped.reset()
    obs, reward, *_, info = shaped.step(np.array([1.0, 1.0], dtype=np.float32))
    got = shaped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    assert got == reward == info["progress"]
    assert shaped.compute_reward(
        np.zeros((2, 2)), np.ones((2, 2)), np.array([info, info])
    ).shape == (2,)
    with pytest.raises(ValueError, match="compute_reward: the 'shaped' reward is read from"):
        shaped.compute_reward(np.zeros(2), np.ones(2), {})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward_type": "exp"}, r"reward_type: must be one of 'sparse', 'dense', 'shaped'"),
        ({"collision_penalty": -1.0}, r"collision_penalty: must be a finite number >= 0"),
        ({"collision_penalty": "10"}, r"collision_penalty: expected a number >= 0"),
        ({"goal_bonus": math.inf}, r"goal_bonus: must be a finite number >= 0"),
        ({"goal_bonus": True}, r"goal_bonus: expected a number >= 0"),
    ],
)
def test_bad_reward_arguments_are_one_error_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OmniNavEnv("paper_like", **kwargs)


def test_max_episode_steps_comes_from_the_case_time_limit_and_truncates_there():
    env = gymnasium.make(ENV_ID, scenario=_wall_world(time_limit=1.5), case="c")
    assert env.spec.max_episode_steps == 30 == env.unwrapped.max_episode_steps  # 1.5 s, 20 Hz
    env.reset()
    steps = 0
    while True:
        steps += 1
        *_, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 30
    assert info["sim_time"] == pytest.approx(1.5)
    # every case of the default scenario: its longest limit (120 s)
    assert gymnasium.make(ENV_ID).spec.max_episode_steps == 2400 == max_episode_steps()
    assert max_episode_steps("dynamic", "d1") == 1200
