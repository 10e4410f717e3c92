"""Returns and advantages against closed-form values on a hand-made env with known rewards."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from envs import CountingEnv
from stable_baselines3.common.env_util import make_vec_env

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce

GAMMA = 0.9
LAMBDA = 0.7
T = 5  # episode length
W, B = 0.5, 2.0  # the critic: V(s) = W * s + B, with s the step index


def linear_critic_model(cls, env, **kwargs):
    # vf=[] makes the critic a single linear layer on the observation: V(s) = W s + B
    kwargs.setdefault("gamma", GAMMA)
    model = cls("MlpPolicy", env, policy_kwargs=dict(net_arch=dict(pi=[8], vf=[])), seed=0, **kwargs)
    with th.no_grad():
        model.policy.value_net.weight.fill_(W)
        model.policy.value_net.bias.fill_(B)
    return model


def value(s):
    return W * s + B


def collect(model):
    _, callback = model._setup_learn(10_000, None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 0)
    buffer = model.rollout_buffer
    return buffer, buffer.advantages[: buffer.pos, 0].copy(), buffer.returns[: buffer.pos, 0].copy()


def rewards(steps):
    return np.arange(steps, dtype=np.float64) + 1.0  # reward of step t is t + 1


def mc_return(t, end, bootstrap):
    """G_t = sum_{k=t}^{end-1} gamma^(k-t) r_k + gamma^(end-t) * bootstrap."""
    r = rewards(end)
    return sum(GAMMA ** (k - t) * r[k] for k in range(t, end)) + GAMMA ** (end - t) * bootstrap


def td_errors(end, bootstrap):
    r = rewards(end)
    next_values = [value(k + 1) for k in range(end - 1)] + [bootstrap]
    return np.array([r[k] + GAMMA * next_values[k] - value(k) for k in range(end)])


def gae(end, bootstrap, lam):
    delta = td_errors(end, bootstrap)
    return np.array([sum((GAMMA * lam) ** (k - t) * delta[k] for k in range(t, end)) for t in range(end)])


# (env factory, kwargs, value after the last step: 0 on termination, V(s_T) on truncation with bootstrapping)
EPISODE_CASES = {
    "terminated": (lambda: CountingEnv(T, terminate=True), {}, 0.0),
    "truncated-bootstrap": (lambda: gym.wrappers.TimeLimit(CountingEnv(T, terminate=False), T), {}, value(T)),
    "truncated-no-bootstrap": (
        lambda: gym.wrappers.TimeLimit(CountingEnv(T, terminate=False), T),
        {"handle_timeout_termination": False},
        0.0,
    ),
}


@pytest.mark.parametrize("case", EPISODE_CASES)
def test_reinforce_monte_carlo_returns(case):
    make_env, kwargs, bootstrap = EPISODE_CASES[case]
    buffer, advantages, returns = collect(linear_critic_model(Reinforce, make_env(), **kwargs))
    expected_returns = np.array([mc_return(t, T, bootstrap) for t in range(T)])
    assert buffer.pos == T
    np.testing.assert_allclose(returns, expected_returns, rtol=1e-5)
    np.testing.assert_allclose(advantages, expected_returns - value(np.arange(T)), rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(buffer.episode_steps[:T, 0], np.arange(T))


@pytest.mark.parametrize("case", EPISODE_CASES)
def test_gae_reinforce_advantages(case):
    make_env, kwargs, bootstrap = EPISODE_CASES[case]
    _, advantages, returns = collect(linear_critic_model(GAEReinforce, make_env(), gae_lambda=LAMBDA, **kwargs))
    np.testing.assert_allclose(advantages, gae(T, bootstrap, LAMBDA), rtol=1e-5, atol=1e-5)
    # The critic still regresses on the Monte-Carlo return
    np.testing.assert_allclose(returns, [mc_return(t, T, bootstrap) for t in range(T)], rtol=1e-5)


@pytest.mark.parametrize("case", EPISODE_CASES)
def test_gae_reinforce_lambda_return_target(case):
    make_env, kwargs, bootstrap = EPISODE_CASES[case]
    model = linear_critic_model(GAEReinforce, make_env(), gae_lambda=LAMBDA, critic_target="lambda_return", **kwargs)
    _, _, returns = collect(model)
    np.testing.assert_allclose(returns, gae(T, bootstrap, LAMBDA) + value(np.arange(T)), rtol=1e-5)


@pytest.mark.parametrize("case", EPISODE_CASES)
def test_one_step_actor_critic_offline_td_errors(case):
    make_env, kwargs, bootstrap = EPISODE_CASES[case]
    _, advantages, returns = collect(linear_critic_model(OneStepActorCritic, make_env(), online=False, **kwargs))
    delta = td_errors(T, bootstrap)
    np.testing.assert_allclose(advantages, delta, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(returns, delta + value(np.arange(T)), rtol=1e-5)


def test_one_step_actor_critic_online_one_transition():
    model = linear_critic_model(OneStepActorCritic, CountingEnv(T, terminate=True), online=True)
    _, callback = model._setup_learn(10_000, None)
    for t in range(T):
        assert model.collect_rollouts(model.env, callback, model.rollout_buffer, 0)
        assert model.rollout_buffer.pos == 1
        # r_t + gamma V(s_{t+1}) - V(s_t), with V = 0 after the terminal step
        next_value = 0.0 if t == T - 1 else value(t + 1)
        assert model.rollout_buffer.advantages[0, 0] == pytest.approx(t + 1 + GAMMA * next_value - value(t), rel=1e-5)
        assert model.rollout_buffer.episode_steps[0, 0] == t


def test_fixed_steps_bootstraps_at_the_cut():
    cut = 3
    _, _, returns = collect(linear_critic_model(Reinforce, CountingEnv(T, terminate=True), n_steps=cut))
    np.testing.assert_allclose(returns, [mc_return(t, cut, value(cut)) for t in range(cut)], rtol=1e-5)


def test_fixed_steps_across_episodes_and_envs():
    # Two envs, 8 steps each: one terminated episode of 5 steps then 3 steps of the next, cut and bootstrapped
    n_steps = 8
    env = make_vec_env(lambda: CountingEnv(T, terminate=True), n_envs=2)
    model = linear_critic_model(GAEReinforce, env, gae_lambda=LAMBDA, n_steps=n_steps)
    buffer, _, _ = collect(model)
    first = gae(T, 0.0, LAMBDA)
    r = rewards(3)
    second_delta = [r[k] + GAMMA * value(k + 1) - value(k) for k in range(3)]
    second = [sum((GAMMA * LAMBDA) ** (k - t) * second_delta[k] for k in range(t, 3)) for t in range(3)]
    for env_idx in range(2):
        np.testing.assert_allclose(buffer.advantages[:n_steps, env_idx], np.concatenate([first, second]), rtol=1e-5, atol=1e-5)
        np.testing.assert_array_equal(buffer.episode_steps[:n_steps, env_idx], [0, 1, 2, 3, 4, 0, 1, 2])
    np.testing.assert_allclose(buffer.returns[:T, 0], [mc_return(t, T, 0.0) for t in range(T)], rtol=1e-5)


def test_several_episodes_per_update():
    buffer, _, returns = collect(linear_critic_model(Reinforce, CountingEnv(T, terminate=True), n_episodes=3))
    assert buffer.pos == 3 * T
    np.testing.assert_allclose(returns, np.tile([mc_return(t, T, 0.0) for t in range(T)], 3), rtol=1e-5)


def test_episode_buffer_grows_past_its_initial_size():
    long_episode = 2500  # longer than the initial storage of the episode buffer
    buffer, _, returns = collect(linear_critic_model(Reinforce, CountingEnv(long_episode, terminate=True), gamma=1.0))
    assert buffer.pos == long_episode
    # gamma = 1: G_t = sum of the remaining rewards (t+1) + ... + T
    t = np.arange(long_episode)
    np.testing.assert_allclose(returns, (long_episode * (long_episode + 1) - t * (t + 1)) / 2, rtol=1e-5)
