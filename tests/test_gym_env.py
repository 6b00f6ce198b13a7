"""The Gymnasium environment ``apf_mujoco/OmniNav-v0`` and its expert ``ApfPolicy``
(the ``rl`` extra): Gymnasium's own checker, the expert against ``run_episode``,
seeding, options, rewards, termination and rendering.
"""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import warnings

import pytest

gymnasium = pytest.importorskip("gymnasium")

import numpy as np  # noqa: E402
from conftest import example_scenario  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

from apf_mujoco.envs import ENV_ID, ApfPolicy, OmniNavEnv  # noqa: E402
from apf_mujoco.extras import MissingExtraError  # noqa: E402
from apf_mujoco.planning.scenario import scenario_from_dict  # noqa: E402
from apf_mujoco.sim.episode import run_episode  # noqa: E402


def _box_world(time_limit: float = 60.0, rays: int = 72, start=(1.0, 2.0), goal=(5.0, 2.0)):
    """A 6 x 4 m world with one box above the straight line from start to goal."""
    return scenario_from_dict(
        {
            "format": 1,
            "name": "box-world",
            "world": {"size": [6.0, 4.0]},
            "sensing": {"rays": rays, "range": 3.0},
            "obstacles": [{"type": "box", "center": [3.0, 3.2], "size": [1.0, 1.0]}],
            "cases": [
                {"name": "c", "start": list(start), "goal": list(goal), "time_limit": time_limit}
            ],
        }
    )


def _drive(env, policy, options=None, seed=None):
    """One episode of ``policy``: driven positions, return, last info, terminated, truncated."""
    obs, info = env.reset(seed=seed, options=options)
    path, ret = [obs["achieved_goal"]], 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        path.append(obs["achieved_goal"])
        ret += reward
        if terminated or truncated:
            return np.array(path), ret, info, terminated, truncated


# ---------------------------------------------------------------- Gymnasium API
def test_gymnasium_env_checker_passes_with_only_the_infinite_bounds_warnings():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", width=160, height=120)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
    finally:
        env.close()
    # pose, velocity and goals are unbounded, as in PointMaze; nothing else may be flagged
    messages = {str(w.message) for w in caught}
    assert all("infinity" in m for m in messages), messages
    assert isinstance(env.unwrapped, OmniNavEnv)


def test_spaces_and_observation_layout():
    scn = example_scenario("paper_like")
    env = OmniNavEnv(scn, "c3")
    obs, info = env.reset(seed=0)
    n = scn.sensing.rays
    assert env.observation_space["observation"].shape == (5 + n,)
    assert env.action_space.shape == (2,)
    assert env.action_space.low.tolist() == [-1.0, -1.0]
    assert env.action_space.high.tolist() == [1.0, 1.0]
    assert obs in env.observation_space
    case = scn.case("c3")
    vec = obs["observation"]
    f32 = np.float32  # the spaces are float32, as Gymnasium-Robotics' PointMaze
    assert vec.dtype == obs["achieved_goal"].dtype == obs["desired_goal"].dtype == f32
    np.testing.assert_array_equal(vec[:2], f32(case.start))
    np.testing.assert_array_equal(obs["achieved_goal"], f32(case.start))
    np.testing.assert_array_equal(obs["desired_goal"], f32(case.goal))
    assert vec[2] == 0.0 and vec[3:5].tolist() == [0.0, 0.0]  # at rest, facing +x
    ranges = vec[5:]
    hits = env.scene.rangefinder_distances()
    # a ray that hits nothing reads the sensing range; hits read their distance
    assert np.isinf(hits).any() and np.isfinite(hits).any()
    np.testing.assert_array_equal(ranges[np.isinf(hits)], f32(scn.sensing.range))
    np.testing.assert_array_equal(ranges[np.isfinite(hits)], f32(hits[np.isfinite(hits)]))
    assert info["case"] == "c3" and info["scenario"] == scn.name and not info["is_success"]


# ------------------------------------------------------------------ the expert
@pytest.mark.parametrize(
    ("scn_name", "case_name"),
    [
        ("paper_like", "c3"),  # known world, planned once
        ("dynamic", "partial"),  # moving target and obstacles, partial map: replans
        ("sensed_rules", "rule-a"),  # unknown world: replans from the rangefinders alone
    ],
)
def test_expert_reaches_the_goal_as_run_episode_does(scn_name, case_name):
    scn = example_scenario(scn_name)
    env = gymnasium.make(ENV_ID, scenario=scn, case=case_name)
    policy = ApfPolicy(env)
    path, ret, info, terminated, truncated = _drive(env, policy)
    res = run_episode(scn, scn.case(case_name))
    assert res.success and info["is_success"] and terminated and not truncated
    assert not info["collision"] and info["contacts"] == []
    assert ret == 1.0  # sparse: the reward of the step that reaches the goal
    assert info["distance"] <= env.unwrapped.goal_tol
    assert policy.replanning == (scn_name != "paper_like")
    # the same commands: the same driven path, control step by control step
    assert path.shape == np.array(res.path).shape
    # (the observations are float32: the float64 path, rounded, exactly)
    np.testing.assert_array_equal(path, np.asarray(res.path, dtype=np.float32))
    assert info["sim_time"] == pytest.approx(res.sim_time_s)


def test_expert_notices_a_new_episode_and_answers_once_per_step():
    scn = example_scenario("paper_like")
    env = OmniNavEnv(scn, "c3")
    policy = ApfPolicy(env)
    obs, _ = env.reset()
    first = policy(obs)
    np.testing.assert_array_equal(policy(obs), first)  # same step: same action
    assert policy.n_plans == 1
    for _ in range(10):
        obs, *_ = env.step(policy(obs))
    with pytest.raises(ValueError, match="observation: its position"):
        policy({**obs, "observation": obs["observation"] + 1.0})
    obs, _ = env.reset(options={"case": "c5"})  # noticed without policy.reset()
    policy(obs)
    assert policy.n_plans == 1
    np.testing.assert_array_equal(policy.plan.path[0], scn.case("c5").start)
    np.testing.assert_allclose(policy.plan.path[-1], scn.case("c5").goal, atol=1e-9)
    policy.reset()  # by hand: plans again from where the robot is
    obs, *_ = env.step(policy(obs))
    policy.reset()
    policy(obs)
    # planned from the robot's float64 state, which the float32 observation rounds
    np.testing.assert_array_equal(np.float32(policy.plan.path[0]), obs["achieved_goal"])


def test_expert_needs_an_omninav_env():
    with pytest.raises(TypeError, match="OmniNavEnv"):
        ApfPolicy(object())
    with pytest.raises(ValueError, match="planner"):
        ApfPolicy(OmniNavEnv("paper_like", "c1"), planner="a-star")


# ------------------------------------------------------------ seeds and options
def test_same_seed_same_observations_and_the_jitter_uses_the_seed():
    scn = example_scenario("paper_like")

    def rollout(seed):
        env = OmniNavEnv(scn, jitter=0.3)  # case drawn at random, start and goal jittered
        obs, _ = env.reset(seed=seed)
        observations = [obs]
        for _ in range(5):
            obs, *_ = env.step(np.array([0.5, -0.3]))
            observations.append(obs)
        return env.case, observations

    case_a, obs_a = rollout(7)
    case_b, obs_b = rollout(7)
    _, obs_c = rollout(8)
    assert case_a == case_b
    for a, b in zip(obs_a, obs_b, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(obs_a[0]["achieved_goal"], obs_c[0]["achieved_goal"])
    # the robot starts at the jittered start, within the jitter of the case's own
    own = scn.case(case_a.name)
    np.testing.assert_array_equal(obs_a[0]["achieved_goal"], np.float32(case_a.start))
    assert case_a.start != own.start and case_a.goal != own.goal
    assert np.abs(np.subtract(case_a.start, own.start)).max() <= 0.3
    assert np.abs(np.subtract(case_a.goal, own.goal)).max() <= 0.3


def test_a_jitter_that_finds_no_valid_point_keeps_the_case_as_it_is():
    env = OmniNavEnv("paper_like", "c1", jitter=1e4)  # every draw leaves the world
    env.reset(seed=0)
    assert env.case == example_scenario("paper_like").case("c1")


def test_jittered_episodes_are_still_reached_by_the_expert():
    env = OmniNavEnv("paper_like", "c5", jitter=0.2)
    policy = ApfPolicy(env)
    for seed in (1, 2):
        path, ret, info, terminated, _ = _drive(env, policy, seed=seed)
        assert terminated
        assert info["is_success"] and not info["collision"] and ret == 1.0
        np.testing.assert_array_equal(path[0], np.float32(env.case.start))
        assert env.case.start != example_scenario("paper_like").case("c5").start


def test_reset_options_choose_scenario_and_case_for_one_episode():
    env = OmniNavEnv("paper_like", "c1")
    _, info = env.reset(options={"scenario": "traps", "case": "u-trap"})
    assert (info["scenario"], info["case"]) == ("traps", "u-trap")
    np.testing.assert_array_equal(env.scene.robot_xy(), (15.0, 12.5))
    _, info = env.reset()
    assert (info["scenario"], info["case"]) == ("paper-like", "c1")
    _, info = env.reset(options={"case": "c7"})
    assert info["case"] == "c7"
    env.reset(options={"scenario": _box_world(), "case": "c"})  # a Scenario object
    assert env.case.name == "c" and env.scenario.name == "box-world"


def _write(tmp_path, scenario_dict) -> str:
    path = tmp_path / "other.json"
    path.write_text(json.dumps(scenario_dict))
    return str(path)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"case": "c99"}, r"options\['case'\]: scenario 'paper-like' has no case named 'c99'"),
        ({"case": 3}, r"options\['case'\]: expected a case name"),
        ({"scenario": "no_such_world.yaml"}, r"options\['scenario'\]: no_such_world.yaml"),
        ({"scenario": "traps"}, r"case \(set when the env was made; pass options"),
        ({"scenario": "rays36"}, r"options\['scenario'\]: .*sensing.rays = 36.*72 rays"),
        ({"scenario": "range5"}, r"options\['scenario'\]: .*sensing.range = 5 m"),
        ({"jitter": -1.0}, r"options\['jitter'\]: must be a finite number"),
        ({"colour": "red"}, r"options: unknown key 'colour'; allowed: scenario, case, jitter"),
        ("c1", r"options: expected a dict"),
    ],
)
def test_bad_reset_options_are_value_errors_naming_the_field(tmp_path, options, match):
    env = OmniNavEnv("paper_like", "c1")
    if isinstance(options, dict) and options.get("scenario") in ("rays36", "range5"):
        sensing = {"rays": 36} if options["scenario"] == "rays36" else {"range": 5.0}
        options = {
            "scenario": _write(
                tmp_path,
                {
                    "format": 1,
                    "name": "other",
                    "world": {"size": [6.0, 4.0]},
                    "sensing": sensing,
                    "cases": [{"name": "c1", "start": [1.0, 1.0], "goal": [5.0, 3.0]}],
                },
            )
        }
    with pytest.raises(ValueError, match=match):
        env.reset(options=options)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"reward_type": "smooth"}, r"reward_type: must be one of 'sparse', 'dense', 'shaped'"),
        ({"case": "c99"}, r"case: scenario 'paper-like' has no case named 'c99'"),
        ({"scenario": 42}, r"scenario: expected a scenario file"),
        ({"render_mode": "human"}, r"render_mode: must be None or 'rgb_array'"),
        ({"jitter": float("nan")}, r"jitter: must be a finite number"),
        ({"goal_tol": 0.0}, r"goal_tol: must be a number > 0"),
        ({"control_hz": 30.0}, r"physics_dt, control_hz: control period"),
        ({"camera": "side"}, r"camera: must be one of top_down, tracking"),
        ({"render_mode": "rgb_array", "width": 161}, r"render width 161"),
    ],
)
def test_bad_constructor_arguments_are_value_errors_naming_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OmniNavEnv(**{"scenario": "paper_like", **kwargs})


def test_bad_actions_and_calls_out_of_order_are_clear_errors():
    env = OmniNavEnv("paper_like", "c1")
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        env.step(np.zeros(2))
    env.reset()
    with pytest.raises(ValueError, match=r"action: must be finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"action: expected shape \(2,\)"):
        env.step(np.zeros(3))
    # numbers only: NumPy would turn "0.5" into 0.5, and drop the imaginary part of 1j
    for action, what in (
        (["0.5", "0.5"], "strings"),
        ("0.5", "strings"),
        (np.array([0.5 + 1j, 0.0]), "complex numbers"),
        ([1j, 0], "complex numbers"),
        ([True, False], "booleans"),
        ([None, 0.5], r"\[None, 0\.5\]"),
    ):
        with pytest.raises(ValueError, match=rf"action: expected two real numbers .*{what}"):
            env.step(action)
    obs, *_ = env.step([1, 0])  # whole numbers are numbers
    assert np.isfinite(obs["achieved_goal"]).all()


# --------------------------------------------------- rewards, ends of episodes
def test_compute_reward_is_vectorised_and_matches_the_step_rewards():
    sparse = OmniNavEnv("paper_like", "c1")
    dense = OmniNavEnv("paper_like", "c1", reward_type="dense")
    achieved = np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 4.0]])
    desired = np.array([[0.05, 0.0], [1.0, 1.2], [0.0, 0.0]])
    np.testing.assert_array_equal(sparse.compute_reward(achieved, desired, {}), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        dense.compute_reward(achieved, desired, {}), np.exp(-np.array([0.05, 0.2, 5.0]))
    )
    for env in (sparse, dense):
        obs, _ = env.reset()
        obs, reward, *_, info = env.step(np.array([1.0, 1.0]))
        assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    assert reward == pytest.approx(np.exp(-info["distance"]))


def test_contact_terminates_without_success():
    env = OmniNavEnv(_box_world(start=(0.5, 2.0)), "c")
    env.reset()
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(np.array([-1.0, 0.0]))
        if terminated:
            break
    assert terminated and not truncated
    assert info["collision"] and not info["is_success"] and reward == 0.0
    assert info["contacts"] == [["robot/disc", "wall_west"]]
    assert env.scene.in_collision()
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(np.zeros(2))


def test_time_limit_truncates():
    env = OmniNavEnv(_box_world(time_limit=1.0), "c")
    env.reset()
    steps = 0
    while True:
        steps += 1
        *_, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 20  # 1 s at 20 Hz
    assert info["sim_time"] == pytest.approx(1.0) and not info["is_success"]


# ------------------------------------------------------------------- rendering
def test_rgb_array_frames_show_the_scene():
    env = gymnasium.make(
        ENV_ID, scenario="paper_like", case="c3", render_mode="rgb_array", width=160, height=120
    )
    try:
        env.reset()
        frame = env.render()
        assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
        assert frame.std() > 10.0  # not blank
        assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 20
        for _ in range(10):
            env.step(np.array([1.0, 0.0]))
        assert not np.array_equal(env.render(), frame)  # the robot moved
    finally:
        env.close()
        env.close()  # closing twice is allowed


# ----------------------------------------------------------------- the extra
def test_missing_gymnasium_is_a_missing_rl_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # import gymnasium -> ImportError
    for name in ("apf_mujoco.envs", "apf_mujoco.envs.omni_nav"):
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(MissingExtraError, match=r"pip install 'apf-mujoco\[rl\]'"):
        importlib.import_module("apf_mujoco.envs")


_PROBE = """
import json, sys
import apf_mujoco, apf_mujoco.cli, apf_mujoco.sim.episode, apf_mujoco.sim.render
import apf_mujoco.planning.replanning
core = "gymnasium" in sys.modules
import gymnasium
env = gymnasium.make("apf_mujoco.envs:apf_mujoco/OmniNav-v0", case="c2")
obs, info = env.reset(seed=0)
print(json.dumps({"core_imports_gymnasium": core, "case": info["case"]}))
"""


def test_core_never_imports_gymnasium_and_make_imports_the_package():
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got == {"core_imports_gymnasium": False, "case": "c2"}
