"""Each algorithm learns on a small env within a short budget, past what an untrained policy scores."""

import gymnasium as gym
import pytest
from envs import TargetEnv
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce

# Evaluated with sampled actions: an untrained policy keeps CartPole up ~20 steps, and scores about -13 on
# TargetEnv (mean ~0 and std 1 against a target uniform in [-1, 1]: 10 steps of 1 + E[s^2]). The
# deterministic policy of an untrained network can balance CartPole for hundreds of steps: not a test of learning.
CARTPOLE = {
    "reinforce": (Reinforce, dict(learning_rate=1e-3, n_critic_updates=10), 15_000, 200.0),
    "gae_reinforce": (GAEReinforce, dict(learning_rate=1e-3, n_critic_updates=10), 15_000, 200.0),
    "one_step_ac": (OneStepActorCritic, dict(learning_rate=1e-3, n_critic_updates=5), 20_000, 80.0),
}
TARGET = {
    "reinforce": (Reinforce, dict(learning_rate=3e-3, n_critic_updates=10), 10_000, -3.0),
    "gae_reinforce": (GAEReinforce, dict(learning_rate=3e-3, n_critic_updates=10), 10_000, -3.0),
    "one_step_ac": (OneStepActorCritic, dict(learning_rate=3e-3), 10_000, -3.0),
    "one_step_ac_online": (OneStepActorCritic, dict(learning_rate=1e-3, online=True), 5_000, -3.0),
}


def score(cls, kwargs, env, budget):
    model = cls("MlpPolicy", env, seed=0, **kwargs)
    untrained, _ = evaluate_policy(model, model.env, n_eval_episodes=20, deterministic=False)
    model.learn(budget)
    trained, _ = evaluate_policy(model, model.env, n_eval_episodes=20, deterministic=False)
    print(f"{cls.__name__} {kwargs}: untrained {untrained:.1f}, trained {trained:.1f} after {budget} steps")
    return untrained, trained


@pytest.mark.parametrize("name", CARTPOLE)
def test_learns_cartpole(name):
    cls, kwargs, budget, threshold = CARTPOLE[name]
    untrained, trained = score(cls, kwargs, gym.make("CartPole-v1"), budget)
    assert untrained < threshold <= trained


@pytest.mark.parametrize("name", TARGET)
def test_learns_continuous_target(name):
    cls, kwargs, budget, threshold = TARGET[name]
    untrained, trained = score(cls, kwargs, TargetEnv(), budget)
    assert untrained < threshold <= trained


@pytest.mark.slow
def test_online_one_step_actor_critic_learns_cartpole():
    untrained, trained = score(OneStepActorCritic, dict(learning_rate=1e-3, online=True), gym.make("CartPole-v1"), 20_000)
    assert untrained < 200.0 <= trained


@pytest.mark.parametrize("name", TARGET)
def test_learns_continuous_target_on_four_envs(name):
    """SB3's first example's shape, make_vec_env(..., n_envs=4): episode mode updates on the 4 envs' complete
    episodes (4 an update, as they end together), online on the batch of their transitions."""
    from stable_baselines3.common.env_util import make_vec_env

    cls, kwargs, budget, threshold = TARGET[name]
    untrained, trained = score(cls, kwargs, make_vec_env(TargetEnv, n_envs=4, seed=0), 2 * budget)
    assert untrained < threshold <= trained
