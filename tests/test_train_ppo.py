"""scripts/train_ppo.py: a few hundred PPO steps after behaviour cloning from ApfPolicy
write the learning curve, the success rates (of the clone, of PPO, of ApfPolicy) and
the model (needs stable-baselines3, the ``rl-train`` extra: skipped without it)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("matplotlib")

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "train_ppo.py"


def _script():
    spec = importlib.util.spec_from_file_location("train_ppo", SCRIPT)
    train_ppo = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(train_ppo)
    return train_ppo


def test_a_short_training_writes_the_curve_and_the_success_rates(tmp_path):
    train_ppo = _script()
    out = tmp_path / "ppo"
    argv = ["--case", "c3", "--timesteps", "200", "--bc-steps", "5", "--bc-episodes", "1"]
    argv += ["--critic-warmup", "100", "--n-steps", "100", "--log-std", "-1.5"]
    assert train_ppo.main([*argv, "--eval-episodes", "1", "--out", str(out)]) == 0
    report = json.loads((out / "success.json").read_text())
    assert report["episodes"] == 1 and report["apf_policy_success_rate"] == 1.0
    for name in ("bc", "ppo"):
        assert 0.0 <= report[f"{name}_success_rate"] <= 1.0
        assert len(report[f"{name}_successes"]) == 1
    assert report["behaviour_cloning"]["expert_transitions"] > 50
    assert report["critic_warmup"] == 100 and report["log_std"] == -1.5
    assert (out / "learning_curve.png").stat().st_size > 1000
    assert (out / "model.zip").exists()


def test_the_warm_up_trains_the_critic_alone(tmp_path):
    """The actor (and its std) are frozen during the critic's warm-up."""
    import torch

    train_ppo = _script()
    args = train_ppo.parse_args(["--n-steps", "64", "--out", str(tmp_path)])
    from stable_baselines3 import PPO

    env = train_ppo.make_env(args, 0)
    model = PPO("MlpPolicy", env, seed=0, n_steps=64, batch_size=64, n_epochs=2)
    actor = train_ppo._actor_parameters(model.policy)
    before = [p.detach().clone() for p in actor]
    critic = [p.detach().clone() for p in model.policy.value_net.parameters()]
    train_ppo.warm_up_critic(model, 64)
    assert all(torch.equal(a, p) for a, p in zip(before, actor, strict=True))
    after = list(model.policy.value_net.parameters())
    assert not all(torch.equal(a, p) for a, p in zip(critic, after, strict=True))
    assert all(p.requires_grad for p in actor)
    env.close()


@pytest.mark.parametrize(
    "option",
    [
        ["--log-std", "2"],
        ["--log-std", "x"],
        ["--learning-rate", "0"],
        ["--clip-range", "1.5"],
        ["--n-steps", "1"],
        ["--bc-noise", "-0.1"],
        ["--critic-warmup", "-1"],
        ["--timesteps", "1.5"],
    ],
)
def test_bad_values_are_refused_with_one_error(option, capsys):
    with pytest.raises(SystemExit) as err:
        _script().parse_args(option)
    assert err.value.code == 2
    assert option[0] in capsys.readouterr().err
