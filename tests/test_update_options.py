"""desired_kl (the actor's learning rate adapted to each update's KL) and ema_decay (a moving average of the weights
that predict uses): their closed-form steps, what they leave unchanged, and their save/load round trip."""

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce
from sb3_hopper.common.pg_algorithm import KL_FACTOR_BOUNDS, KL_FACTOR_STEP
from tests.envs import TargetEnv


def _model(cls=GAEReinforce, n_envs=2, **kwargs):
    env = DummyVecEnv([TargetEnv] * n_envs)
    if cls is not OneStepActorCritic and "n_episodes" not in kwargs:
        kwargs.setdefault("n_steps", 16)
    return cls("MlpPolicy", env, seed=0, device="cpu", **kwargs)


def _parameters(policy) -> list[np.ndarray]:
    return [param.detach().numpy().copy() for param in policy.parameters()]


class _Record(BaseCallback):
    """The policy's parameters and the actor's learning rate at the start of each rollout (after each update)."""

    def __init__(self):
        super().__init__()
        self.parameters, self.learning_rates, self.ema = [], [], []

    def _on_rollout_start(self) -> None:
        self.parameters.append(_parameters(self.model.policy))
        self.learning_rates.append(self.model.policy.optimizer.param_groups[0]["lr"])
        if self.model.ema_policy is not None:
            self.ema.append(_parameters(self.model.ema_policy))

    def _on_step(self) -> bool:
        return True


@pytest.mark.parametrize(
    ("name", "value"),
    [("desired_kl", 0.0), ("desired_kl", -1e-3), ("desired_kl", float("nan")), ("desired_kl", True),
     ("ema_decay", 1.0), ("ema_decay", 0.0), ("ema_decay", "0.9")],
)  # fmt: skip
def test_bad_values_are_refused_by_name(name, value):
    with pytest.raises(ValueError, match=f"{name}="):
        _model(**{name: value})


def test_kl_is_measured_and_the_factor_follows_it():
    """A learning rate far too large for the target: the factor falls by 1.5 an update; far too small: it rises;
    the logged KL is the Gaussians' KL from before the update to after it, computed here directly."""
    model = _model(learning_rate=0.05, desired_kl=1e-6)
    model.set_logger(configure(None, []))
    model.learn(16 * 2)  # one update
    assert model.kl_lr_factor == pytest.approx(1 / KL_FACTOR_STEP)
    kl = model.logger.name_to_value["train/approx_kl"]
    assert kl > 2e-6

    # The KL the update made, directly: a fresh model of the same seed, its distribution before and after one step
    again = _model(learning_rate=0.05, desired_kl=1e-6)
    again.set_logger(configure(None, []))
    before = {}

    class Keep(BaseCallback):
        def _on_rollout_end(self) -> None:
            buffer = self.model.rollout_buffer
            before["obs"] = th.as_tensor(buffer.observations.reshape(-1, 1))
            with th.no_grad():
                before["dist"] = self.model.policy.get_distribution(before["obs"]).distribution

        def _on_step(self) -> bool:
            return True

    again.learn(16 * 2, callback=Keep())
    with th.no_grad():
        after = again.policy.get_distribution(before["obs"]).distribution
    direct = th.distributions.kl_divergence(before["dist"], after).sum(-1).mean().item()
    assert kl == pytest.approx(direct, rel=1e-5)

    small = _model(learning_rate=1e-7, desired_kl=1.0)
    small.set_logger(configure(None, []))
    small.learn(16 * 2 * 3)  # three updates
    assert small.kl_lr_factor == pytest.approx(KL_FACTOR_STEP**3)


def test_the_factor_multiplies_the_schedule_and_stays_bounded():
    record = _Record()
    model = _model(learning_rate=lambda progress: 1e-7 * progress, desired_kl=1.0)
    model.learn(16 * 2 * 20, callback=record)
    assert model.kl_lr_factor == KL_FACTOR_BOUNDS[1]  # 1.5 ** 20 > 100: held at the bound
    # The rate update j (from 1) used: the schedule's value at its progress (1 - j rollouts of 32 steps out of 640)
    # times the factor that the j - 1 updates before it made
    rates = record.learning_rates[1:]  # the first rollout comes before any update
    assert len(rates) == 19
    for j, rate in enumerate(rates, start=1):
        factor = min(KL_FACTOR_STEP ** (j - 1), KL_FACTOR_BOUNDS[1])
        assert rate == pytest.approx(1e-7 * (1 - j * 32 / 640) * factor, rel=1e-6)


def test_the_online_update_goes_to_torch_with_desired_kl():
    assert _model(OneStepActorCritic, online=True).numpy_engine() is not None
    assert _model(OneStepActorCritic, online=True, desired_kl=0.01).numpy_engine() is None


@pytest.mark.parametrize(("cls", "kwargs"), [(GAEReinforce, {}), (Reinforce, {"n_episodes": 2}),
                                             (OneStepActorCritic, {"online": True})])  # fmt: skip
def test_ema_leaves_training_unchanged_and_averages_the_weights(cls, kwargs):
    """Same seed, with and without the average: the same trained weights after every update, bit for bit (evaluating
    through predict draws no random number); the average is decay * average + (1 - decay) * weights, update by update."""
    decay = 0.9
    plain, averaged = _Record(), _Record()
    _model(cls, **kwargs).learn(400, callback=plain)
    model = _model(cls, ema_decay=decay, **kwargs)
    model.learn(400, callback=averaged)
    assert len(plain.parameters) == len(averaged.parameters) > 3
    for ours, theirs in zip(plain.parameters, averaged.parameters, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_array_equal(a, b)
    expected = averaged.parameters[0]  # the average starts at the initial weights
    for index, ema in enumerate(averaged.ema):
        for want, got in zip(expected, ema, strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)
        if index + 1 < len(averaged.parameters):  # the next update's weights
            trained = averaged.parameters[index + 1]
            expected = [decay * e + (1 - decay) * w for e, w in zip(expected, trained, strict=True)]


def test_predict_uses_the_average_and_it_survives_save_load(tmp_path):
    model = _model(ema_decay=0.5, desired_kl=0.01)
    model.learn(16 * 2 * 5)
    observations = np.linspace(-1, 1, 7, dtype=np.float32)[:, None]
    actions, _ = model.predict(observations, deterministic=True)
    np.testing.assert_array_equal(actions, model.ema_policy.predict(observations, deterministic=True)[0])
    assert not np.allclose(actions, model.policy.predict(observations, deterministic=True)[0])
    factor = model.kl_lr_factor
    model.save(tmp_path / "model.zip")
    loaded = GAEReinforce.load(tmp_path / "model.zip", device="cpu")
    np.testing.assert_array_equal(loaded.predict(observations, deterministic=True)[0], actions)
    assert loaded.kl_lr_factor == factor and loaded.ema_decay == 0.5
    for a, b in zip(_parameters(loaded.ema_policy), _parameters(model.ema_policy), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_model_without_them_saves_as_before(tmp_path):
    model = _model()
    model.save(tmp_path / "model.zip")
    loaded = GAEReinforce.load(tmp_path / "model.zip", device="cpu")
    assert loaded.ema_policy is None and loaded.desired_kl is None and loaded.kl_lr_factor == 1.0


@pytest.mark.parametrize("value", [0.0, -0.1, 1.5, float("nan"), False, "0.01"])
def test_a_bad_tau_is_refused_by_name(value):
    with pytest.raises(ValueError, match=r"tau=.* is invalid: expected a number in \(0, 1\]"):
        _model(OneStepActorCritic, online=True, tau=value)


class _Returns(BaseCallback):
    """At each rollout's end: the rewards, returns, episode starts and the last observation, and the target critic's
    values of that observation (computed here)."""

    def __init__(self):
        super().__init__()
        self.seen = []

    def _on_rollout_end(self) -> None:
        buffer, model = self.model.rollout_buffer, self.model
        last = th.as_tensor(self.locals["new_obs"])
        with th.no_grad():
            bootstrap = model.target_policy.predict_values(last).flatten().numpy()
            own = model.policy.predict_values(last).flatten().numpy()
        self.seen.append((buffer.rewards[0].copy(), buffer.returns[0].copy(), self.locals["dones"].copy(), bootstrap, own))

    def _on_step(self) -> bool:
        return True


def test_the_target_critic_bootstraps_the_one_step_return_and_follows_the_critic_by_tau():
    """Online: the critic's target is r + gamma V_target(s') where the episode goes on (0 after a termination), with
    the target's own values, not the critic's; after each update the target is (1 - tau) target + tau critic."""
    tau = 0.05
    record, returns = _Record(), _Returns()

    class Target(BaseCallback):
        def __init__(self):
            super().__init__()
            self.target = []

        def _on_rollout_start(self) -> None:
            self.target.append(_parameters(self.model.target_policy))

        def _on_step(self) -> bool:
            return True

    target = Target()
    model = _model(OneStepActorCritic, online=True, tau=tau, gamma=0.9)
    model.learn(60, callback=[record, returns, target])
    differs = 0
    for rewards, returned, dones, bootstrap, own in returns.seen:
        np.testing.assert_allclose(returned, rewards + 0.9 * bootstrap * (1 - dones), rtol=1e-5, atol=1e-6)
        differs += int(not np.allclose(bootstrap, own))
    assert differs > 0  # the target's values are not the critic's
    critic_ids = {id(param) for param in model.policy.critic_parameters()}
    critic = [index for index, param in enumerate(model.policy.parameters()) if id(param) in critic_ids]
    assert critic and len(critic) < len(list(model.policy.parameters()))
    expected = [target.target[0][index] for index in critic]  # the copy starts as the critic
    for step in range(1, len(target.target)):
        weights = [record.parameters[step][index] for index in critic]
        expected = [(1 - tau) * e + tau * w for e, w in zip(expected, weights, strict=True)]
        for want, got in zip(expected, [target.target[step][index] for index in critic], strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)
    # The actor's half of the copy is never moved
    actor = [index for index in range(len(target.target[0])) if index not in critic]
    for index in actor:
        np.testing.assert_array_equal(target.target[-1][index], target.target[0][index])


def test_tau_1_is_no_target_critic():
    """A target moved all the way at each update is the critic itself: the same training as without one."""
    plain, hard = _Record(), _Record()
    _model(GAEReinforce).learn(200, callback=plain)
    _model(GAEReinforce, tau=1.0).learn(200, callback=hard)
    for ours, theirs in zip(plain.parameters, hard.parameters, strict=True):
        for a, b in zip(ours, theirs, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)


def test_the_target_critic_survives_save_load(tmp_path):
    model = _model(OneStepActorCritic, online=True, tau=0.01)
    model.learn(100)
    model.save(tmp_path / "model.zip")
    loaded = OneStepActorCritic.load(tmp_path / "model.zip", device="cpu")
    assert loaded.tau == 0.01
    for a, b in zip(_parameters(loaded.target_policy), _parameters(model.target_policy), strict=True):
        np.testing.assert_array_equal(a, b)
