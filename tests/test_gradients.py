"""The actor's and the critic's updates against direct computations."""

import copy
import math

import numpy as np
import pytest
import torch as th
from envs import CountingEnv, TargetEnv

from sb3_hopper import GAEReinforce, NonFiniteLossError, OneStepActorCritic, Reinforce

LR = 0.01
SGD = dict(optimizer_class=th.optim.SGD, optimizer_kwargs={})


def collected_model(cls=Reinforce, env=None, **kwargs):
    kwargs.setdefault("policy_kwargs", dict(net_arch=dict(pi=[8], vf=[]), **SGD))
    model = cls("MlpPolicy", env if env is not None else TargetEnv(), seed=0, **kwargs)
    _, callback = model._setup_learn(10_000, None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 0)
    return model


def snapshot(params):
    return [p.detach().clone() for p in params]


def gaussian_log_prob(policy, obs, action):
    """log N(action; mean(s), exp(clamp(W s + b))^2), written out."""
    mean = policy.action_net(policy.mlp_extractor.policy_net(obs))
    log_std = policy.log_std_net(obs).clamp(*policy._log_std_bounds)
    return (-0.5 * ((action - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum()


@pytest.mark.parametrize("discounted", [False, True])
@pytest.mark.parametrize("cls", [Reinforce, GAEReinforce, OneStepActorCritic])
def test_actor_step_is_the_policy_gradient_estimate(cls, discounted):
    model = collected_model(cls, learning_rate=LR, n_critic_updates=1, discounted_policy_gradient=discounted)
    policy = model.policy
    data = model.rollout_buffer.get()
    actor_params = policy.actor_parameters()
    reference = copy.deepcopy(policy)
    reference_params = reference.actor_parameters()

    # Direct estimate: (1/N) sum_t [gamma^t] A_t grad log pi(a_t|s_t), one sample at a time
    n = len(data.advantages)
    gradient = [th.zeros_like(p) for p in reference_params]
    for i in range(n):
        weight = data.advantages[i].item() * (model.gamma ** data.episode_steps[i].item() if discounted else 1.0)
        grads = th.autograd.grad(gaussian_log_prob(reference, data.observations[i], data.actions[i]), reference_params)
        for total, grad in zip(gradient, grads, strict=True):
            total += weight * grad / n

    before = snapshot(actor_params)
    model.train()
    # SGD on the loss -(A log pi).mean() moves the parameters by +lr * gradient
    for old, new, grad in zip(before, actor_params, gradient, strict=True):
        th.testing.assert_close(new - old, LR * grad, rtol=1e-4, atol=1e-7)


def test_critic_takes_exactly_n_steps_with_its_own_learning_rate():
    n_critic_updates, critic_lr = 3, 0.05
    model = collected_model(learning_rate=LR, critic_learning_rate=critic_lr, n_critic_updates=n_critic_updates)
    data = model.rollout_buffer.get()
    # The linear critic V(s) = w s + b trained by hand: n full-batch SGD steps on the MSE
    w = model.policy.value_net.weight.detach().clone().requires_grad_(True)
    b = model.policy.value_net.bias.detach().clone().requires_grad_(True)
    for _ in range(n_critic_updates):
        loss = ((data.observations @ w.T + b).flatten() - data.returns).pow(2).mean()
        grad_w, grad_b = th.autograd.grad(loss, [w, b])
        with th.no_grad():
            w -= critic_lr * grad_w
            b -= critic_lr * grad_b
    model.train()
    th.testing.assert_close(model.policy.value_net.weight, w.detach())
    th.testing.assert_close(model.policy.value_net.bias, b.detach())
    assert [group["lr"] for group in model.critic_optimizer.param_groups] == [critic_lr]
    assert [group["lr"] for group in model.policy.optimizer.param_groups] == [LR]


def test_adam_step_counts_and_disjoint_optimizers():
    model = collected_model(n_critic_updates=7, policy_kwargs=dict(net_arch=[16, 16]))
    model.train()
    actor_ids = {id(p) for group in model.policy.optimizer.param_groups for p in group["params"]}
    critic_ids = {id(p) for group in model.critic_optimizer.param_groups for p in group["params"]}
    assert actor_ids.isdisjoint(critic_ids)
    assert actor_ids | critic_ids == {id(p) for p in model.policy.parameters()}
    assert {int(state["step"]) for state in model.critic_optimizer.state.values()} == {7}
    assert {int(state["step"]) for state in model.policy.optimizer.state.values()} == {1}


def test_critic_loop_leaves_the_actor_untouched():
    model = collected_model(n_critic_updates=5, policy_kwargs=dict(net_arch=[16, 16]))
    actor_params = model.policy.actor_parameters()
    original_step = model.critic_optimizer.step
    calls = []

    def checked_step(*args, **kwargs):
        before = snapshot(actor_params)
        result = original_step(*args, **kwargs)
        for old, new in zip(before, actor_params, strict=True):
            assert th.equal(old, new)
        calls.append(1)
        return result

    model.critic_optimizer.step = checked_step
    model.train()
    assert len(calls) == 5


def test_gradient_clipping_bounds_the_actor_step():
    max_grad_norm = 1e-3
    model = collected_model(learning_rate=LR, max_grad_norm=max_grad_norm)
    before = snapshot(model.policy.actor_parameters())
    model.train()
    step = th.cat([(new - old).flatten() for old, new in zip(before, model.policy.actor_parameters(), strict=True)])
    assert step.norm().item() == pytest.approx(LR * max_grad_norm, rel=1e-3)


def test_normalizing_a_single_advantage_gives_no_nan():
    model = OneStepActorCritic("MlpPolicy", TargetEnv(), online=True, normalize_advantage=True, seed=0)
    model.learn(50)
    assert model._n_updates == 50
    assert all(th.isfinite(p).all() for p in model.policy.parameters())


class NaNRewardEnv(CountingEnv):
    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        return obs, float("nan"), terminated, truncated, info


@pytest.mark.parametrize("cls", [Reinforce, OneStepActorCritic])
def test_nan_loss_stops_training_and_keeps_the_parameters(cls):
    model = cls("MlpPolicy", NaNRewardEnv(5), seed=0)
    before = snapshot(model.policy.parameters())
    with pytest.raises(NonFiniteLossError, match="at update 1 "):
        model.learn(100)
    for old, new in zip(before, model.policy.parameters(), strict=True):
        assert th.equal(old, new)


def test_state_independent_std_is_selectable():
    model = Reinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(state_dependent_std=False, log_std_init=-1.0), seed=0)
    assert not hasattr(model.policy, "log_std_net")
    assert isinstance(model.policy.log_std, th.nn.Parameter)
    assert any(p is model.policy.log_std for p in model.policy.actor_parameters())
    obs = th.tensor(np.array([[-1.0], [0.5]], dtype=np.float32))
    std = model.policy.get_distribution(obs).distribution.stddev.detach().numpy()
    np.testing.assert_allclose(std, np.exp(-1.0), rtol=1e-6)


def test_state_dependent_std_is_clamped_and_varies_with_the_state():
    model = Reinforce("MlpPolicy", TargetEnv(), policy_kwargs=dict(log_std_bounds=(-2.0, 1.0)), seed=0)
    obs = th.tensor([[-1.0], [0.0], [1.0]])
    with th.no_grad():
        model.policy.log_std_net.weight.fill_(10.0)
        model.policy.log_std_net.bias.fill_(0.0)
        std = model.policy.get_distribution(obs).distribution.stddev.flatten().numpy()
    np.testing.assert_allclose(std, np.exp([-2.0, 0.0, 1.0]), rtol=1e-6)
