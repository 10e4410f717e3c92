"""EnvPoolVecEnv: the same environment as gymnasium's, with SB3's VecEnv conventions."""

import gymnasium as gym
import numpy as np
import pytest
from helpers import hide_module
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecNormalize

from sb3_hopper import Reinforce
from sb3_hopper.common.vec_env import ENVPOOL_INSTALL, make_vec_env

pytest.importorskip("envpool")

# No reset noise: both start every episode from the same state; a short time limit puts truncations in the run
SAME_START = {"reset_noise_scale": 0.0, "max_episode_steps": 40}


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Hopper-v5"])
def test_same_trajectories_as_gymnasium_across_episode_boundaries(env_id):
    pool = make_vec_env(env_id, n_envs=3, seed=0, vec_env="envpool", env_kwargs=SAME_START)
    reference = make_vec_env(env_id, n_envs=3, seed=0, env_kwargs=SAME_START)
    np.testing.assert_allclose(pool.reset(), reference.reset(), atol=1e-6)
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for _ in range(400):
        actions = rng.uniform(-1, 1, (3, 3)) * 0.5
        obs, rewards, dones, infos = pool.step(actions)
        ref_obs, ref_rewards, ref_dones, ref_infos = reference.step(actions)
        np.testing.assert_allclose(obs, ref_obs, atol=1e-5)
        np.testing.assert_allclose(rewards, ref_rewards, atol=1e-5)
        np.testing.assert_array_equal(dones, ref_dones)
        for idx in np.flatnonzero(dones):
            info, ref_info = infos[idx], ref_infos[idx]
            assert info["TimeLimit.truncated"] == ref_info["TimeLimit.truncated"]
            np.testing.assert_allclose(info["terminal_observation"], ref_info["terminal_observation"], atol=1e-5)
            assert info["episode"]["l"] == ref_info["episode"]["l"]
            assert info["episode"]["r"] == pytest.approx(ref_info["episode"]["r"], abs=1e-3)
            ends["truncated" if info["TimeLimit.truncated"] else "terminated"] += 1
    assert ends["terminated"] > 0 and ends["truncated"] > 0, ends


def test_seeding_gives_the_same_episodes_and_another_seed_others():
    def first_obs(seed):
        env = make_vec_env("Hopper-v4", n_envs=2, seed=seed, vec_env="envpool")
        return env.reset()

    np.testing.assert_array_equal(first_obs(3), first_obs(3))
    assert not np.allclose(first_obs(3), first_obs(4))
    env = make_vec_env("Hopper-v4", n_envs=2, seed=3, vec_env="envpool")
    env.reset()
    env.seed(3)  # what an algorithm's seed does: the next reset starts the same episodes again
    np.testing.assert_array_equal(env.reset(), first_obs(3))


def test_vecnormalize_evaluation_and_the_logger_work_on_top():
    env = VecNormalize(make_vec_env("Hopper-v4", n_envs=2, seed=0, vec_env="envpool"))
    model = Reinforce("MlpPolicy", env, n_steps=64, n_critic_updates=1, seed=0)
    model.learn(256)
    assert len(model.ep_info_buffer) > 0  # episode statistics reached the logger's buffer
    raw = make_vec_env("Hopper-v4", n_envs=1, seed=1, vec_env="envpool")
    returns, lengths = evaluate_policy(model, raw, n_eval_episodes=3, return_episode_rewards=True)
    assert len(returns) == 3 and all(length >= 1 for length in lengths)


def test_learns_cartpole_as_through_gymnasium():
    # The threshold and budget of test_learning's CartPole test for Reinforce
    env = make_vec_env("CartPole-v1", n_envs=1, seed=0, vec_env="envpool")
    model = Reinforce("MlpPolicy", env, learning_rate=1e-3, n_critic_updates=10, seed=0)
    untrained, _ = evaluate_policy(model, env, n_eval_episodes=20, deterministic=False)
    model.learn(15_000)
    trained, _ = evaluate_policy(model, env, n_eval_episodes=20, deterministic=False)
    assert untrained < 200.0 <= trained


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match="vec_env='gpu'"):
        make_vec_env("Hopper-v4", vec_env="gpu")
    with pytest.raises(ValueError, match="env_id='NoSuchEnv-v0' is not an EnvPool task"):
        make_vec_env("NoSuchEnv-v0", vec_env="envpool")
    with pytest.raises(ValueError, match="wrapper_class"):
        make_vec_env("Hopper-v4", vec_env="envpool", wrapper_class=gym.wrappers.ClipAction)
    with pytest.raises(ValueError, match="num_threads=2 is EnvPool's"):
        make_vec_env("Hopper-v4", num_threads=2)


def test_without_envpool_the_switch_says_how_to_install_it(monkeypatch):
    hide_module(monkeypatch, "envpool")
    with pytest.raises(ImportError, match="sb3-hopper\\[envpool\\]") as error:
        make_vec_env("Hopper-v4", vec_env="envpool")
    assert ENVPOOL_INSTALL in str(error.value)


def test_batched_evaluation_on_envpool_gives_gymnasiums_returns():
    # Several envs evaluated at once on EnvPool measure what they measure on gymnasium: with no reset noise,
    # a deterministic policy gets the very same return in every episode on both
    from sb3_hopper.callbacks import AUCEvalCallback

    model = Reinforce("MlpPolicy", make_vec_env("Hopper-v4", n_envs=1, seed=0, env_kwargs=SAME_START), seed=0)
    callbacks = [
        AUCEvalCallback(make_vec_env("Hopper-v4", n_envs=5, seed=1, vec_env=vec_env, env_kwargs=SAME_START),
                        n_eval_episodes=12, eval_at_start=True, verbose=0)
        for vec_env in ("dummy", "envpool")
    ]  # fmt: skip
    model.learn(1, callback=callbacks)
    gymnasium, envpool = (np.array(callback.results[0]) for callback in callbacks)
    assert len(gymnasium) == len(envpool) == 12
    np.testing.assert_allclose(envpool, gymnasium[0], rtol=1e-4)
    np.testing.assert_allclose(gymnasium, gymnasium[0], rtol=1e-4)
