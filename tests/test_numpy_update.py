"""The NumPy update of one-step rollouts learns what torch's update learns: gradients, steps, whole runs and fallbacks."""

import copy
import sys
from pathlib import Path

import numpy as np
import pytest
import torch as th
from envs import CountingEnv, TargetEnv
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from torch import nn

from sb3_hopper import GAEReinforce, NonFiniteLossError, OneStepActorCritic, Reinforce
from sb3_hopper.common.numpy_update import NumpyActorCriticUpdate
from sb3_hopper.common.policies import PGActorCriticPolicy

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
from online_reference import CASES, arrays, train  # noqa: E402

REFERENCE = np.load(DATA / "online_reference.npz")


@pytest.mark.parametrize("case", CASES)
def test_numpy_update_learns_the_reference_parameters(case):
    # The reference was learned by torch's update, before the NumPy path existed (tests/data/online_reference.py)
    fast = train(case)
    assert isinstance(fast.numpy_engine(), NumpyActorCriticUpdate)
    plain = train(case, numpy_update=False)
    assert plain.numpy_engine() is None and plain._numpy_engine is None
    assert fast._n_updates == plain._n_updates == CASES[case][2] // CASES[case][0]
    # torch's path matched the reference to 1e-6 on the machine that made it; torch's CPU kernels round differently
    # from one CPU to another, and a run's updates grow a last-bit difference to ~1e-2 on others. So the NumPy path is
    # held to torch's on this machine and to the reference at 1e-3, and torch's path to the reference at 1e-2
    torch_arrays = arrays(plain, case)
    for name, model, reference, rtol in (
        ("numpy", fast, REFERENCE, 1e-3), ("numpy against torch", fast, torch_arrays, 1e-3),
        ("torch", plain, REFERENCE, 1e-2),
    ):  # fmt: skip
        result = arrays(model, case)
        assert result.keys() == {key for key in REFERENCE.files if key.startswith(f"{case}/")}
        for key, value in result.items():
            np.testing.assert_allclose(value, reference[key], rtol=rtol, atol=rtol * 0.1, err_msg=f"{name} {key}")


def _model(policy_kwargs=None, n_envs=4, seed=0, **kwargs):
    env = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=seed)
    return OneStepActorCritic("MlpPolicy", env, online=True, seed=seed, policy_kwargs=policy_kwargs, **kwargs)


def _learned(numpy_update, steps, callback=None, **kwargs):
    # Built and trained before the next model is built: the actions' noise is torch's global generator,
    # which a model seeds when it is built
    model = _model(**kwargs)
    model.numpy_update = numpy_update
    model.learn(steps, callback=callback)
    return model


def _assert_same_parameters(model, reference, atol=1e-5):
    for (name, value), ref in zip(model.policy.state_dict().items(), reference.policy.state_dict().values(), strict=True):
        np.testing.assert_allclose(value.numpy(), ref.numpy(), atol=atol, err_msg=name)


def _grads(params):
    return [param.grad.clone() for param in params]


@pytest.mark.parametrize(
    "policy_kwargs",
    [
        {},
        {"squash_mean": True},
        {"state_dependent_std": False, "log_std_init": -0.7},
        {"activation_fn": nn.ReLU, "net_arch": {"pi": [16, 8], "vf": [32]}},
        {"squash_mean": True, "state_dependent_std": False, "activation_fn": nn.ReLU},
    ],
)
@pytest.mark.parametrize("max_grad_norm", [None, 0.05])
def test_gradients_and_steps_equal_autograd_and_torch_adam(policy_kwargs, max_grad_norm):
    model = _model(policy_kwargs, max_grad_norm=max_grad_norm, ent_coef=0.1)
    policy = model.policy
    with th.no_grad():  # away from the initial weights, so every layer and both sides of each clamp matter
        for param in policy.parameters():
            param.add_(th.randn_like(param) * 0.3)
        if policy.state_dependent_std:
            policy.log_std_net.bias[:1] = th.tensor([3.0])  # above the bound 2: clamped, no gradient there
    reference = copy.deepcopy(model)  # torch's update on the same parameters and optimizer states
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(6, 3)).astype(np.float32)
    actions = rng.normal(size=(6, 1)).astype(np.float32)
    weights, returns = rng.normal(size=6).astype(np.float32), rng.normal(size=6).astype(np.float32)
    engine = model.numpy_engine()
    assert isinstance(engine, NumpyActorCriticUpdate)

    for _ in range(3):  # three steps: Adam's moments and bias correction after the first
        policy_loss, entropy_loss, std = engine.actor_loss(obs, actions, weights, ent_coef=0.1)
        norm = engine.actor_step(max_grad_norm)
        value_loss = engine.critic_loss(obs, returns)
        critic_norm = engine.critic_step(max_grad_norm)

        ref = reference.policy
        distribution = ref.get_distribution(th.as_tensor(obs))
        log_prob = distribution.log_prob(th.as_tensor(actions))
        ref_policy_loss = -(th.as_tensor(weights) * log_prob).mean()
        ref_entropy_loss = -distribution.entropy().mean()
        ref_norm = reference._optimizer_step(ref.optimizer, ref_policy_loss + 0.1 * ref_entropy_loss)
        ref_value_loss = nn.functional.mse_loss(ref.predict_values(th.as_tensor(obs)).flatten(), th.as_tensor(returns))
        ref_critic_norm = reference._optimizer_step(reference.critic_optimizer, ref_value_loss)

        assert policy_loss == pytest.approx(ref_policy_loss.item(), rel=1e-5, abs=1e-6)
        assert entropy_loss == pytest.approx(ref_entropy_loss.item(), rel=1e-5)
        assert std == pytest.approx(distribution.distribution.stddev.mean().item(), rel=1e-5)
        assert value_loss == pytest.approx(ref_value_loss.item(), rel=1e-5)
        if max_grad_norm is None:
            assert norm is critic_norm is ref_norm is ref_critic_norm is None
        else:
            assert norm == pytest.approx(ref_norm.item(), rel=1e-5)
            assert critic_norm == pytest.approx(ref_critic_norm.item(), rel=1e-5)
        # The gradients (clipped where asked) and the parameters after the step
        for param, ref_param in zip(policy.parameters(), ref.parameters(), strict=True):
            np.testing.assert_allclose(param.grad.numpy(), ref_param.grad.numpy(), rtol=1e-4, atol=1e-6)
            np.testing.assert_allclose(param.detach().numpy(), ref_param.detach().numpy(), rtol=1e-5, atol=1e-7)
    # Torch's own optimizer state is the engine's: its moments and step counts
    for optimizer, ref_optimizer in ((policy.optimizer, ref.optimizer), (model.critic_optimizer, reference.critic_optimizer)):
        for param, ref_param in zip(optimizer.param_groups[0]["params"], ref_optimizer.param_groups[0]["params"], strict=True):
            state, ref_state = optimizer.state[param], ref_optimizer.state[ref_param]
            assert float(state["step"]) == float(ref_state["step"]) == 3
            for key in ("exp_avg", "exp_avg_sq"):
                expected = ref_state[key].numpy()  # sums of near-cancelling terms: a tolerance on the tensor's scale
                np.testing.assert_allclose(state[key].numpy(), expected, rtol=1e-4, atol=1e-4 * np.abs(expected).max())


@pytest.mark.parametrize("first", [True, False])
def test_each_update_continues_where_the_other_stopped(first):
    switched = _learned(first, 400)
    switched.numpy_update = not first  # from the other's parameters and Adam state
    switched.learn(400, reset_num_timesteps=False)
    assert float(switched.critic_optimizer.state[switched.policy.value_net.weight]["step"]) == 200
    _assert_same_parameters(switched, _learned(False, 800))


def test_save_load_and_replaced_tensors_rebuild_the_engine(tmp_path):
    model = _model()
    model.learn(200)
    engine = model.numpy_engine()
    assert engine is not None
    model.save(tmp_path / "model.zip")
    loaded = OneStepActorCritic.load(tmp_path / "model.zip", env=make_vec_env("Pendulum-v1", n_envs=4, seed=0))
    for value, reference in zip(loaded.policy.state_dict().values(), model.policy.state_dict().values(), strict=True):
        assert th.equal(value, reference)
    assert loaded._numpy_engine is None  # not saved: built on the loaded tensors at their first use
    loaded.learn(100, reset_num_timesteps=False)
    assert isinstance(loaded.numpy_engine(), NumpyActorCriticUpdate)
    for param in loaded.critic_optimizer.param_groups[0]["params"]:
        assert float(loaded.critic_optimizer.state[param]["step"]) == 200 // 4 + 100 // 4

    other = _model(seed=1)
    model.set_parameters(other.get_parameters())  # load_state_dict: in place, new optimizer state objects
    assert not engine.valid()
    assert model.numpy_engine() is not engine
    model.policy.value_net.weight.data = model.policy.value_net.weight.data.clone()  # a new storage
    rebuilt = model.numpy_engine()
    assert rebuilt is not None and rebuilt.valid()
    before = model.policy.value_net.weight.detach().clone()
    model.learn(8, reset_num_timesteps=False)
    assert not th.equal(before, model.policy.value_net.weight)  # the step reached the torch parameter


def test_a_critic_changed_between_rollout_and_update_is_seen():
    # The update reuses the rollout's critic pass: not where a callback changed the critic in between
    class Shift(BaseCallback):
        def _on_step(self):
            return True

        def _on_rollout_end(self):
            with th.no_grad():
                self.model.policy.value_net.bias.add_(0.5)

    fast = _learned(True, 200, callback=Shift())
    assert fast.numpy_engine() is not None
    _assert_same_parameters(fast, _learned(False, 200, callback=Shift()))


class _OwnCritic(OneStepActorCritic):
    def fit_critic(self, observations, returns):
        return super().fit_critic(observations, returns)


@pytest.mark.parametrize(
    "make",
    [
        lambda: _model({"activation_fn": nn.ELU}),  # an activation the engine does not know
        lambda: _model({"optimizer_class": th.optim.RMSprop}),
        lambda: _model({"optimizer_kwargs": {"weight_decay": 1e-3}}),
        lambda: _model({"optimizer_kwargs": {"amsgrad": True}}),
        lambda: OneStepActorCritic("MlpPolicy", "CartPole-v1", online=True, seed=0),  # categorical actions
        lambda: _OwnCritic("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2, seed=0), online=True, seed=0),
        lambda: OneStepActorCritic("MlpPolicy", TargetEnv(), online=False, seed=0),  # episodes
        lambda: GAEReinforce("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2, seed=0), n_steps=8, seed=0),
    ],
)
def test_other_models_take_torchs_update(make):
    model = make()
    model.learn(64)
    assert model.numpy_engine() is None and model._n_updates > 0


def test_a_custom_forward_takes_torchs_update():
    class Forward(PGActorCriticPolicy):
        def forward(self, obs, deterministic=False):
            return super().forward(obs, deterministic)

    model = OneStepActorCritic(Forward, make_vec_env("Pendulum-v1", n_envs=2, seed=0), online=True, seed=0)
    model.learn(32)
    assert model.numpy_engine() is None


class _NaNRewardEnv(CountingEnv):
    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        return obs, float("nan"), terminated, truncated, info


def test_a_nan_loss_stops_the_numpy_update_before_it_changes_the_parameters():
    model = OneStepActorCritic("MlpPolicy", _NaNRewardEnv(5), online=True, seed=0)
    before = [param.detach().clone() for param in model.policy.parameters()]
    with pytest.raises(NonFiniteLossError, match="policy_loss is nan at update 1 "):
        model.learn(10)
    assert isinstance(model.numpy_engine(), NumpyActorCriticUpdate)
    for old, new in zip(before, model.policy.parameters(), strict=True):
        assert th.equal(old, new)


def test_logger_keys_are_torchs():
    fast = _learned(True, 40, max_grad_norm=0.5)
    plain = _learned(False, 40, max_grad_norm=0.5)
    keys = {key for key in plain.logger.name_to_value if key.startswith("train/")}
    assert keys == {key for key in fast.logger.name_to_value if key.startswith("train/")}
    assert {"train/grad_norm", "train/critic_grad_norm", "train/explained_variance", "train/std"} <= keys
    for key in keys:
        assert fast.logger.name_to_value[key] == pytest.approx(plain.logger.name_to_value[key], rel=1e-4, abs=1e-6)


def test_reinforce_with_one_step_rollouts_takes_it_too():
    # The engine is the base class's: any one-step rollout takes it (here REINFORCE's bootstrapped n_steps=1)
    models = []
    for numpy_update in (True, False):
        model = Reinforce("MlpPolicy", make_vec_env("Pendulum-v1", n_envs=2, seed=0), n_steps=1, seed=0)
        model.numpy_update = numpy_update
        models.append(model.learn(200))
    assert models[0].numpy_engine() is not None and models[1].numpy_engine() is None
    _assert_same_parameters(*models, atol=1e-3)  # 100 updates of 80 critic steps each: 8000 Adam steps of rounding


class ChangeAt(BaseCallback):
    """Apply ``change(model)`` once, at the step ``at`` of training (as a user's callback may)."""

    def __init__(self, at: int, change):
        super().__init__()
        self.at, self.change = at, change

    def _on_step(self) -> bool:
        if self.num_timesteps == self.at:
            self.change(self.model)
        return True


def _set_group(optimizer: str, key: str, value):
    def change(model):
        optimizer_ = model.policy.optimizer if optimizer == "actor" else model.critic_optimizer
        optimizer_.param_groups[0][key] = value

    return change


def _freeze(model):
    model.policy.action_net.weight.requires_grad_(False)


def _gradient_hook(model):
    model.policy.value_net.weight.register_hook(lambda grad: grad * 3.0)


def _forward_hook(model):
    model.policy.mlp_extractor.policy_net[0].register_forward_hook(lambda module, args, output: output * 0.5)


def _shrink(optimizer, args, kwargs):
    with th.no_grad():
        for param in optimizer.param_groups[0]["params"]:
            param.mul_(0.99)


def _step_hook(model):
    model.critic_optimizer.register_step_post_hook(_shrink)


# Each change, and whether the engine takes it (built again with the new values) or hands the update to torch.
# AMSGrad switched on mid-training is left out: torch's own Adam fails on it (no max_exp_avg_sq in its state)
LATER_CHANGES = {
    "actor betas": (_set_group("actor", "betas", (0.5, 0.9)), True),
    "critic eps": (_set_group("critic", "eps", 1e-2), True),
    "critic weight decay": (_set_group("critic", "weight_decay", 0.1), False),
    "a frozen parameter": (_freeze, False),
    "a gradient hook": (_gradient_hook, False),
    "a forward hook": (_forward_hook, False),
    "an optimizer step hook": (_step_hook, False),
}


@pytest.mark.parametrize("change", LATER_CHANGES)
def test_a_change_after_the_build_is_computed_as_torch_computes_it(change):
    """A callback that changes the optimizers' options, freezes a parameter or adds a hook after the engine was
    built: the engine is built again with the new values where it computes them, and hands the update to torch
    where it does not, at that step; the parameters are torch's (they parted by 4-200% of how far they moved when
    the engine checked its preconditions only when it was built)."""
    apply, rebuilt = LATER_CHANGES[change]
    runs = []
    for numpy_update in (True, False):
        model = OneStepActorCritic("MlpPolicy", TargetEnv(), online=True, seed=1)
        model.numpy_update = numpy_update
        model.learn(80, callback=ChangeAt(30, apply))
        runs.append(model)
    assert (runs[0].numpy_engine() is not None) == rebuilt
    for numpy_param, torch_param in zip(runs[0].policy.parameters(), runs[1].policy.parameters(), strict=True):
        assert th.allclose(numpy_param, torch_param, atol=1e-6), change
