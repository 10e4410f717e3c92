"""The speed-ups change nothing that is learned: the fast paths against the plain ones, on fixed seeds."""

import copy

import numpy as np
import pytest
import torch as th
from algos import CONFIGS
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.env_util import make_vec_env
from torch import nn

from sb3_hopper import GAEReinforce, Reinforce
from sb3_hopper.common.numpy_actor import NumpyGaussianActor
from sb3_hopper.common.pg_algorithm import _listens


def _train(cls, kwargs, fast, n_envs=1, steps=600):
    env = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)
    model = cls("MlpPolicy", env, seed=0, **kwargs)
    model.policy.fast_rollout = fast
    model.learn(steps)
    return model


@pytest.mark.parametrize("config", CONFIGS)
def test_fast_rollout_learns_the_same_parameters_as_the_distribution_path(config):
    cls, kwargs = CONFIGS[config]
    fast = _train(cls, kwargs, fast=True)
    plain = _train(cls, kwargs, fast=False)
    assert isinstance(fast.policy._fast_actor, NumpyGaussianActor)
    assert plain.policy._fast_actor is None  # never built: the plain run took the distribution path
    assert fast.num_timesteps == plain.num_timesteps
    assert fast._n_updates == plain._n_updates > 0
    for (name, value), (_, reference) in zip(fast.policy.state_dict().items(), plain.policy.state_dict().items(), strict=True):
        np.testing.assert_allclose(value.numpy(), reference.numpy(), atol=1e-5, err_msg=name)


@pytest.mark.parametrize(
    "policy_kwargs",
    [
        {},
        {"state_dependent_std": False, "log_std_init": -0.7},
        {"activation_fn": nn.ReLU, "net_arch": [32, 16, 8]},
        {"squash_mean": True},
        {"squash_mean": True, "state_dependent_std": False},
    ],
)
def test_numpy_actor_draws_the_distribution_paths_actions(policy_kwargs):
    model = Reinforce("MlpPolicy", "Hopper-v4", seed=0, policy_kwargs=policy_kwargs)
    with th.no_grad():  # weights away from their initial values, so every layer matters
        for param in model.policy.parameters():
            param.add_(th.randn_like(param) * 0.3)
        if model.policy.state_dependent_std:  # one log std above the bounds (-5, 2), one below: clamped
            model.policy.log_std_net.bias[:2] = th.tensor([4.0, -8.0])
    obs = np.random.default_rng(0).normal(size=(8, 11))
    th.manual_seed(1)
    fast = model.policy.rollout_actions(obs)
    model.policy.fast_rollout = False
    th.manual_seed(1)
    plain = model.policy.rollout_actions(obs)
    assert fast.shape == plain.shape == (8, 3)
    np.testing.assert_allclose(fast, plain, atol=1e-5)


def test_numpy_actor_sees_updates_loads_and_replaced_storage():
    model = Reinforce("MlpPolicy", "Hopper-v4", seed=0)
    other = Reinforce("MlpPolicy", "Hopper-v4", seed=1)
    obs = np.random.default_rng(0).normal(size=(4, 11))

    def both():
        th.manual_seed(0)
        fast = model.policy.rollout_actions(obs)
        model.policy.fast_rollout = False
        th.manual_seed(0)
        plain = model.policy.rollout_actions(obs)
        model.policy.fast_rollout = True
        return fast, plain

    before, _ = both()
    model.set_parameters(other.get_parameters())  # load_state_dict: in place
    fast, plain = both()
    np.testing.assert_allclose(fast, plain, atol=1e-5)
    assert not np.allclose(fast, before)
    actor = model.policy._fast_actor
    model.policy.action_net.weight.data = model.policy.action_net.weight.data.clone() * 2  # a new storage
    fast, plain = both()
    np.testing.assert_allclose(fast, plain, atol=1e-5)
    assert model.policy._fast_actor is not actor
    assert copy.deepcopy(model.policy)._fast_actor is None  # a copy builds its own, on its own parameters


def test_other_policies_take_the_distribution_path():
    model = Reinforce("MlpPolicy", "CartPole-v1", seed=0)  # categorical actions
    actions = model.policy.rollout_actions(np.zeros((1, 4), dtype=np.float32))
    assert model.policy._fast_actor is False and actions.shape == (1,)
    model = Reinforce("MlpPolicy", "Pendulum-v1", seed=0, policy_kwargs={"activation_fn": nn.ELU})
    model.policy.rollout_actions(np.zeros((1, 3)))
    assert model.policy._fast_actor is False


def test_rollout_values_are_the_per_step_values():
    checked = []

    class Check(BaseCallback):
        def _on_step(self):
            return True

        def _on_rollout_end(self):  # after the rollout's one critic pass, before the update
            buffer = self.model.rollout_buffer
            with th.no_grad():
                for step in range(buffer.pos):
                    obs = th.as_tensor(buffer.observations[step])
                    per_step = self.model.policy.predict_values(obs).flatten().numpy()
                    np.testing.assert_allclose(buffer.values[step], per_step, atol=1e-5)
            checked.append(buffer.pos)

    model = GAEReinforce("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=3, seed=0), n_steps=50, seed=0)
    model.learn(300, callback=Check())
    assert checked == [50, 50]


class _Count(BaseCallback):
    def _on_step(self):
        return True


def test_callbacks_still_see_every_step_and_their_locals():
    seen = []

    class Record(BaseCallback):
        def _on_step(self):
            seen.append((self.num_timesteps, len(self.locals["infos"]), self.locals["dones"].shape))
            return True

    model = GAEReinforce("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2, seed=0), n_steps=16, seed=0)
    model.learn(64, callback=Record())
    assert [timesteps for timesteps, *_ in seen] == list(range(2, 66, 2))
    assert all(n_infos == 2 and shape == (2,) for _, n_infos, shape in seen)


def test_an_empty_callback_is_not_listening():
    assert not _listens(ConvertCallback(None))
    assert not _listens(CallbackList([ConvertCallback(None)]))
    assert _listens(CallbackList([ConvertCallback(None), _Count()]))
    assert _listens(ConvertCallback(lambda _locals, _globals: True))
