"""A user's policy subclass is what the rollout samples from: each override reaches the rollout as it reaches predict()."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.torch_layers import FlattenExtractor, MlpExtractor
from torch import nn

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce
from sb3_hopper.common.numpy_actor import NumpyGaussianActor
from sb3_hopper.common.policies import PGActorCriticPolicy

# A near-deterministic Gaussian (std = exp(-20)), so that the rollout's actions show the distribution's mean
SHARP = {"state_dependent_std": False, "log_std_init": -20.0}


class MeanAt1_5(PGActorCriticPolicy):
    """The issue's reproduction: get_distribution moves the mean."""

    def get_distribution(self, obs):
        distribution = super().get_distribution(obs)
        distribution.distribution.loc = th.full_like(distribution.distribution.loc, 1.5)
        return distribution


class ShiftedFromFeatures(PGActorCriticPolicy):
    def _distribution_from_features(self, pi_features):
        distribution = super()._distribution_from_features(pi_features)
        distribution.distribution.loc = distribution.distribution.loc - 0.7
        return distribution


class ScaledFlatten(FlattenExtractor):
    def forward(self, observations):
        return super().forward(observations) * 3.0 + 1.0


class ScaledFeaturesPolicy(PGActorCriticPolicy):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, features_extractor_class=ScaledFlatten, **kwargs)


class HalfTanh(nn.Tanh):
    def forward(self, input):
        return 0.5 * th.tanh(input) + 0.25


class HalfTanhPolicy(PGActorCriticPolicy):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, activation_fn=HalfTanh, **kwargs)


class ShiftedActorLatent(MlpExtractor):
    def forward_actor(self, features):
        return super().forward_actor(features) + 0.5


class ShiftedLatentPolicy(PGActorCriticPolicy):
    def _build_mlp_extractor(self):
        self.mlp_extractor = ShiftedActorLatent(self.features_dim, self.net_arch, self.activation_fn, self.device)


class ShiftedLinear(nn.Linear):
    def forward(self, input):
        return super().forward(input) + 0.9


class ShiftedHeadPolicy(PGActorCriticPolicy):
    def _build(self, lr_schedule):
        super()._build(lr_schedule)
        head = ShiftedLinear(self.action_net.in_features, self.action_net.out_features)
        head.load_state_dict(self.action_net.state_dict())
        self.action_net = head
        self.optimizer = self.optimizer_class(self.actor_parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)


OVERRIDES = {
    "get_distribution": MeanAt1_5,
    "_distribution_from_features": ShiftedFromFeatures,
    "features extractor's forward": ScaledFeaturesPolicy,
    "activation type": HalfTanhPolicy,
    "mlp extractor's forward_actor": ShiftedLatentPolicy,
    "action head's forward": ShiftedHeadPolicy,
}


def test_the_issue_reproduction_samples_the_overridden_mean():
    model = GAEReinforce(MeanAt1_5, "Pendulum-v1", n_steps=256, seed=0, policy_kwargs={"log_std_init": -4.0})
    model.learn(256)
    assert model.rollout_buffer.actions[:256].mean() == pytest.approx(1.5, abs=0.01)
    assert model.policy._fast_actor is False


@pytest.mark.parametrize("override", OVERRIDES)
@pytest.mark.parametrize("cls", [GAEReinforce, Reinforce, OneStepActorCritic])
def test_each_override_changes_the_rollout_as_it_changes_predict(override, cls):
    kwargs = {"n_steps": 64} if cls is GAEReinforce else {}
    model = cls(OVERRIDES[override], "Pendulum-v1", seed=0, policy_kwargs=SHARP, **kwargs)
    stock = cls("MlpPolicy", "Pendulum-v1", seed=0, policy_kwargs=SHARP, **kwargs)
    with th.no_grad():  # weights away from their initial values (the mean starts near 0), the same in both
        for param in model.policy.parameters():
            param.add_(th.randn(param.shape, generator=th.Generator().manual_seed(param.numel())) * 0.2)
    stock.policy.load_state_dict(model.policy.state_dict())
    seen = {}

    def record(locals_, _globals):  # the rollout's actions before any update (learn stops at the first step)
        seen["obs"], seen["actions"] = locals_["self"]._last_obs.copy(), locals_["actions"].copy()
        return False

    model.learn(10, callback=record)
    assert model.policy._fast_actor is False  # the override turned the NumPy actor off
    predicted, _ = model.policy.predict(seen["obs"], deterministic=True)
    np.testing.assert_allclose(np.clip(seen["actions"], -2, 2), predicted, atol=1e-5)
    with th.no_grad():  # predict()'s action before its clipping to the action space
        mode = model.policy.get_distribution(th.as_tensor(seen["obs"])).get_actions(deterministic=True).numpy()
        stock_mode = stock.policy.get_distribution(th.as_tensor(seen["obs"])).get_actions(deterministic=True).numpy()
    np.testing.assert_allclose(seen["actions"], mode, atol=1e-5)
    # The override makes a difference: the stock policy's mean is elsewhere on the same observation
    assert np.abs(mode - stock_mode).max() > 0.01


def test_a_forward_override_gives_the_rollouts_actions_and_values_as_in_a2c():
    class ConstantForward(PGActorCriticPolicy):
        def forward(self, obs, deterministic=False):
            actions, values, log_prob = super().forward(obs, deterministic)
            return th.full_like(actions, 0.3), th.full_like(values, 7.0), log_prob

    checked = []

    class Check(BaseCallback):
        def _on_step(self):
            return True

        def _on_rollout_end(self):  # after the rollout's values, before the update
            np.testing.assert_allclose(self.model.rollout_buffer.actions, 0.3)
            np.testing.assert_allclose(self.model.rollout_buffer.values, 7.0)
            checked.append(self.model.rollout_buffer.pos)

    model = GAEReinforce(
        ConstantForward, make_vec_env("Pendulum-v1", n_envs=2, seed=0), n_steps=32, critic_target="lambda_return", seed=0
    )
    assert model.policy.rollout_through_forward
    model.learn(64, callback=Check())
    assert checked == [32]
    # Advantages are lambda-returns minus forward's values (the cut's values come from predict_values)
    buffer = model.rollout_buffer
    np.testing.assert_allclose(buffer.returns - buffer.advantages, 7.0, atol=1e-5)


def test_a_predict_values_override_gives_the_rollouts_values():
    class ConstantValue(PGActorCriticPolicy):
        def predict_values(self, obs):
            return super().predict_values(obs) * 0.0 - 2.5  # still a function of the critic's parameters

    model = GAEReinforce(ConstantValue, "Pendulum-v1", n_steps=50, seed=0)
    model.learn(50)
    buffer = model.rollout_buffer
    np.testing.assert_allclose(buffer.values, -2.5)
    # TD(lambda) with V = -2.5 everywhere: the last advantage is r + gamma V - V
    np.testing.assert_allclose(buffer.advantages[-1], buffer.rewards[-1] + (model.gamma - 1) * -2.5, atol=1e-5)
    assert isinstance(model.policy._fast_actor, NumpyGaussianActor)  # the actor is still the stock one


@pytest.mark.parametrize("cls", [GAEReinforce, Reinforce, OneStepActorCritic])
def test_the_stock_policy_keeps_the_fast_paths(cls):
    model = cls("MlpPolicy", "Pendulum-v1", seed=0)
    model.learn(300)
    assert model.policy.stock_actor() and not model.policy.rollout_through_forward
    assert isinstance(model.policy._fast_actor, NumpyGaussianActor)


def test_a_subclass_that_overrides_nothing_keeps_the_fast_paths():
    class Renamed(PGActorCriticPolicy):
        pass

    class Flatten2(FlattenExtractor):
        pass

    model = Reinforce(Renamed, "Pendulum-v1", seed=0, policy_kwargs={"features_extractor_class": Flatten2})
    model.learn(300)
    assert isinstance(model.policy._fast_actor, NumpyGaussianActor)


def test_image_observations_are_not_taken_by_the_numpy_actor():
    # preprocess_obs divides images by 255: the NumPy actor does not, so it must not stand in
    from gymnasium import spaces

    image = spaces.Box(0, 255, (8, 8, 1), np.uint8)
    policy = PGActorCriticPolicy(image, spaces.Box(-1, 1, (2,)), lambda _: 1e-3, features_extractor_class=FlattenExtractor)
    policy.rollout_actions(np.zeros((1, 8, 8, 1), dtype=np.uint8))
    assert policy._fast_actor is False


@pytest.mark.parametrize("constant", [0.0, 1.0])
def test_gae_with_a_constant_value_from_forward_as_sb3s_test_gae(constant):
    # SB3's tests/test_gae.py: a policy whose forward gives a constant value, on episodes of known rewards
    from envs import CountingEnv

    class ConstantValue(PGActorCriticPolicy):
        def forward(self, obs, deterministic=False):
            actions, values, log_prob = super().forward(obs, deterministic)
            return actions, th.full_like(values, constant), log_prob

    length, gamma, gae_lambda = 4, 0.9, 0.8
    checked = []

    class CheckGAE(BaseCallback):
        def _on_step(self):
            return True

        def _on_rollout_end(self):
            rewards = np.tile(np.arange(1.0, length + 1), 2)  # two whole episodes, each ending in a termination
            advantages = np.zeros(2 * length)
            for n in reversed(range(2 * length)):
                terminal = (n + 1) % length == 0
                delta = rewards[n] + (0.0 if terminal else gamma * constant) - constant
                advantages[n] = delta + (0.0 if terminal else gamma * gae_lambda * advantages[n + 1])
            buffer = self.model.rollout_buffer
            np.testing.assert_allclose(buffer.advantages.flatten(), advantages, atol=1e-5)
            np.testing.assert_allclose(buffer.returns.flatten(), advantages + constant, atol=1e-5)
            checked.append(True)

    model = GAEReinforce(
        ConstantValue,
        CountingEnv(episode_length=length),
        n_steps=2 * length,
        gamma=gamma,
        gae_lambda=gae_lambda,
        critic_target="lambda_return",
        seed=1,
    )
    model.learn(2 * length, callback=CheckGAE())
    assert checked == [True]
