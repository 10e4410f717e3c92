"""Save/load round trips: predictions, both optimizers, every hyperparameter, continued training."""

import numpy as np
import pytest
import torch as th
from algos import CONFIGS
from envs import TargetEnv
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce


def assert_same_state(first: dict, second: dict):
    assert first.keys() == second.keys()
    for key in first:
        if isinstance(first[key], dict):
            assert_same_state(first[key], second[key])
        elif isinstance(first[key], th.Tensor):
            assert th.equal(first[key], second[key]), key
        else:
            assert first[key] == second[key], key


@pytest.mark.parametrize("config", CONFIGS)
def test_save_load_round_trip(config, tmp_path):
    cls, kwargs = CONFIGS[config]
    model = cls("MlpPolicy", TargetEnv(), seed=0, critic_learning_rate=2e-3, n_critic_updates=3, **kwargs)
    model.learn(200)
    model.save(tmp_path / "model.zip")
    loaded = cls.load(tmp_path / "model.zip", env=TargetEnv())

    obs = np.random.default_rng(0).uniform(-1, 1, size=(16, 1)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    assert_same_state(model.policy.state_dict(), loaded.policy.state_dict())
    assert_same_state(model.policy.optimizer.state_dict(), loaded.policy.optimizer.state_dict())
    assert_same_state(model.critic_optimizer.state_dict(), loaded.critic_optimizer.state_dict())
    hyperparameters = ["learning_rate", "critic_learning_rate", "gamma", "gae_lambda", "n_critic_updates", "n_steps"]
    hyperparameters += ["n_episodes", "critic_target", "ent_coef", "max_grad_norm", "normalize_advantage"]
    hyperparameters += ["discounted_policy_gradient", "handle_timeout_termination", "_n_updates", "num_timesteps"]
    for name in hyperparameters:
        assert getattr(loaded, name) == getattr(model, name), name
    assert loaded.critic_lr_schedule(1.0) == pytest.approx(2e-3)
    assert loaded.critic_optimizer.param_groups[0]["lr"] == pytest.approx(2e-3)

    # Training continues, with both optimizers' states carried on
    updates = loaded._n_updates
    loaded.learn(200, reset_num_timesteps=False)
    assert loaded._n_updates > updates
    assert loaded.num_timesteps >= 400


def test_schedules_survive_save_load(tmp_path):
    model = Reinforce("MlpPolicy", TargetEnv(), learning_rate=lambda p: 1e-3 * p, critic_learning_rate=lambda p: 2e-3 * p)
    model.save(tmp_path / "model.zip")
    loaded = Reinforce.load(tmp_path / "model.zip")
    assert loaded.lr_schedule(0.5) == pytest.approx(5e-4)
    assert loaded.critic_lr_schedule(0.5) == pytest.approx(1e-3)


def test_load_without_env_predicts_and_keeps_policy_kwargs(tmp_path):
    policy_kwargs = dict(net_arch=dict(pi=[32], vf=[16]), state_dependent_std=True, log_std_bounds=(-3.0, 1.0))
    model = GAEReinforce("MlpPolicy", TargetEnv(), seed=1, policy_kwargs=policy_kwargs)
    model.save(tmp_path / "gae")
    loaded = GAEReinforce.load(tmp_path / "gae")
    assert loaded.policy._log_std_bounds == (-3.0, 1.0)
    assert loaded.policy.mlp_extractor.policy_net[0].out_features == 32
    obs = np.zeros((1,), dtype=np.float32)
    assert loaded.predict(obs, deterministic=True)[0].shape == (1,)


def test_fixed_steps_model_with_several_envs_loads(tmp_path):
    model = Reinforce("MlpPolicy", make_vec_env(TargetEnv, n_envs=4), n_steps=16, seed=0)
    model.learn(128)
    model.save(tmp_path / "m")
    loaded = Reinforce.load(tmp_path / "m", env=make_vec_env(TargetEnv, n_envs=4))
    assert loaded.n_envs == 4 and loaded.n_episodes is None
    loaded.learn(128)


def test_vecnormalize_statistics_round_trip(tmp_path):
    env = VecNormalize(make_vec_env(TargetEnv, n_envs=2), gamma=0.9)
    model = OneStepActorCritic("MlpPolicy", env, online=True, gamma=0.9, seed=0)
    model.learn(300)
    model.save(tmp_path / "m")
    env.save(tmp_path / "vecnormalize.pkl")
    restored = VecNormalize.load(tmp_path / "vecnormalize.pkl", make_vec_env(TargetEnv, n_envs=2))
    np.testing.assert_array_equal(restored.obs_rms.mean, env.obs_rms.mean)
    loaded = OneStepActorCritic.load(tmp_path / "m", env=restored)
    loaded.learn(100, reset_num_timesteps=False)
