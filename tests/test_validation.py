"""Bad input raises a ValueError at construction that names the parameter, the value and what is accepted."""

import gymnasium as gym
import numpy as np
import pytest
from envs import TargetEnv
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce

BAD_VALUES = [
    (Reinforce, "gamma", 0.0, r"gamma=0.0 .*\(0.0, 1.0\]"),
    (Reinforce, "gamma", 1.5, r"gamma=1.5 .*\(0.0, 1.0\]"),
    (GAEReinforce, "gae_lambda", -0.1, r"gae_lambda=-0.1 .*\[0.0, 1.0\]"),
    (GAEReinforce, "gae_lambda", 1.01, r"gae_lambda=1.01 .*\[0.0, 1.0\]"),
    (Reinforce, "learning_rate", 0.0, r"learning_rate=0.0 .*positive"),
    (Reinforce, "learning_rate", -1e-3, r"learning_rate=-0.001 .*positive"),
    (OneStepActorCritic, "critic_learning_rate", -1.0, r"critic_learning_rate=-1.0 .*positive"),
    (Reinforce, "learning_rate", lambda _: 0.0, r"learning_rate=0.0 .*schedule"),
    (Reinforce, "n_critic_updates", 0, r"n_critic_updates=0 .*>= 1"),
    (Reinforce, "n_episodes", 0, r"n_episodes=0 .*>= 1"),
    (Reinforce, "n_steps", 0, r"n_steps=0 .*>= 1"),
    (Reinforce, "n_steps", 2.5, r"n_steps=2.5 .*integer"),
    (GAEReinforce, "critic_target", "td", r"critic_target='td' .*lambda_return"),
    (Reinforce, "max_grad_norm", 0.0, r"max_grad_norm=0.0 .*positive"),
    (OneStepActorCritic, "online", "yes", r"online='yes'"),
]


@pytest.mark.parametrize(("cls", "name", "value", "message"), BAD_VALUES)
def test_bad_hyperparameter(cls, name, value, message):
    def make_env():
        raise AssertionError("the env must not be built before the hyperparameters are checked")

    with pytest.raises(ValueError, match=message):
        cls("MlpPolicy", make_vec_env(TargetEnv) if name == "online" else make_env, **{name: value})


def test_n_steps_and_n_episodes_together():
    with pytest.raises(ValueError, match="n_steps=8 and n_episodes=2"):
        Reinforce("MlpPolicy", TargetEnv(), n_steps=8, n_episodes=2)


def test_unsupported_action_space():
    class DictActionEnv(TargetEnv):
        def __init__(self):
            super().__init__()
            self.action_space = gym.spaces.Dict({"a": gym.spaces.Discrete(2)})

    with pytest.raises(ValueError, match=r"action space Dict.* accepted spaces are Box, Discrete"):
        Reinforce("MlpPolicy", DictActionEnv())


def test_sb3_policy_is_refused():
    with pytest.raises(ValueError, match=r"policy=ActorCriticPolicy .* PGActorCriticPolicy"):
        Reinforce(ActorCriticPolicy, TargetEnv())


def test_bad_policy_kwargs():
    with pytest.raises(ValueError, match=r"log_std_bounds=\(1.0, -1.0\)"):
        Reinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(log_std_bounds=(1.0, -1.0)))
    with pytest.raises(ValueError, match="use_sde=True is not supported"):
        Reinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(use_sde=True))


@pytest.mark.parametrize("net_arch", [[-5], [0], [64, 0], dict(pi=[64], vf=[0]), dict(pi=[64], qf=[64]), "64", [64.0]])
def test_bad_net_arch_is_refused(net_arch):
    # A width of 0 builds (torch warns) and leaves a network whose output is its bias; -5 fails inside torch
    with pytest.raises(ValueError, match=r"net_arch=.* is invalid: expected None, a list of layer widths"):
        GAEReinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(net_arch=net_arch))


def test_net_arch_forms_are_accepted():
    for net_arch in (None, [], [8], dict(pi=[8, 8], vf=[4]), dict(vf=[4])):
        model = GAEReinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(net_arch=net_arch))
        assert model.policy.net_arch == (net_arch if net_arch is not None else dict(pi=[64, 64], vf=[64, 64]))


def test_valid_edges_are_accepted():
    GAEReinforce("MlpPolicy", TargetEnv(), gamma=1.0, gae_lambda=0.0, n_steps=1)
    Reinforce("MlpPolicy", TargetEnv(), n_episodes=np.int64(2))
