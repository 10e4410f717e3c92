"""Hopper-v4 and Hopper-v5 smoke runs: a few thousand steps, save, load, predict."""

import numpy as np
import pytest
from algos import CONFIGS
from stable_baselines3.common.env_util import make_vec_env

HOPPER_CONFIGS = ["reinforce-episodes", "gae-steps", "1ac-offline", "1ac-online"]


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Hopper-v5"])
@pytest.mark.parametrize("config", HOPPER_CONFIGS)
def test_hopper_smoke(config, env_id, tmp_path):
    cls, kwargs = CONFIGS[config]
    steps = 500 if config == "1ac-online" else 2000
    n_envs = 2 if "n_steps" in kwargs else 1
    model = cls("MlpPolicy", make_vec_env(env_id, n_envs=n_envs, seed=0), seed=0, **kwargs)
    model.learn(steps)
    assert model.num_timesteps >= steps and model._n_updates > 0
    model.save(tmp_path / "hopper")
    loaded = cls.load(tmp_path / "hopper", env=make_vec_env(env_id, n_envs=n_envs, seed=1))
    obs = loaded.env.reset()
    action, _ = loaded.predict(obs, deterministic=True)
    assert action.shape == (n_envs, 3)
    np.testing.assert_array_equal(action, model.predict(obs, deterministic=True)[0])
    assert np.all(np.abs(loaded.predict(obs)[0]) < np.inf)
