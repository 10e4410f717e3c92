"""The SB3 contract: env ids, VecEnvs, callbacks, progress bar, logger keys, predict."""

import gymnasium as gym
import numpy as np
import pytest
from algos import CONFIGS
from envs import TargetEnv
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_hopper import GAEReinforce, OneStepActorCritic, Reinforce
from sb3_hopper.common import PGActorCriticPolicy


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("env_id", ["CartPole-v1", "Pendulum-v1"])
def test_run_from_env_id(config, env_id):
    cls, kwargs = CONFIGS[config]
    model = cls("MlpPolicy", env_id, seed=0, n_critic_updates=2, **kwargs)
    assert isinstance(model.policy, PGActorCriticPolicy)
    model.learn(300)
    assert model.num_timesteps >= 300
    action, _ = model.predict(model.env.observation_space.sample())
    assert model.env.action_space.contains(action if env_id == "Pendulum-v1" else int(action))


@pytest.mark.parametrize("env_id", ["MountainCarContinuous-v0", "Acrobot-v1"])
def test_fixed_steps_with_several_envs(env_id):
    env = make_vec_env(env_id, n_envs=4, seed=0)
    model = GAEReinforce("MlpPolicy", env, n_steps=32, n_critic_updates=2, seed=0)
    model.learn(4 * 32 * 3)
    assert model._n_updates == 3
    assert model.rollout_buffer.pos * model.n_envs == 128


class MultiDiscreteEnv(gym.Env):
    observation_space = gym.spaces.Box(-1, 1, (2,), np.float32)
    action_space = gym.spaces.MultiDiscrete([3, 2])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), float(action[0] == 2), bool(self.np_random.random() < 0.1), False, {}


def test_multi_discrete_actions():
    model = Reinforce("MlpPolicy", MultiDiscreteEnv(), n_critic_updates=1, seed=0)
    model.learn(200)
    assert model.predict(np.zeros(2, np.float32))[0].shape == (2,)


def test_vecnormalize_and_callbacks(tmp_path):
    env = VecNormalize(make_vec_env(TargetEnv, n_envs=2, seed=0))
    eval_env = VecNormalize(make_vec_env(TargetEnv, n_envs=1, seed=1), training=False, norm_reward=False)

    class CountSteps(BaseCallback):
        def __init__(self):
            super().__init__()
            self.steps = self.rollouts = 0

        def _on_step(self):
            assert {"infos", "dones", "rewards", "new_obs"} <= set(self.locals)
            self.steps += 1
            return True

        def _on_rollout_end(self):
            self.rollouts += 1

    counter = CountSteps()
    evaluation = EvalCallback(eval_env, eval_freq=50, n_eval_episodes=2, log_path=str(tmp_path), warn=False)
    checkpoints = CheckpointCallback(save_freq=100, save_path=str(tmp_path / "ckpt"), save_vecnormalize=True)
    model = Reinforce("MlpPolicy", env, n_steps=25, n_critic_updates=2, seed=0)
    model.learn(400, callback=CallbackList([counter, evaluation, checkpoints]), progress_bar=True)
    assert counter.steps == 200 and counter.rollouts == 8
    assert len(np.load(tmp_path / "evaluations.npz")["timesteps"]) == 4
    assert len(list((tmp_path / "ckpt").glob("rl_model_*_steps.zip"))) == 2


def test_callback_can_stop_training():
    class StopAt(BaseCallback):
        def _on_step(self):
            return self.num_timesteps < 30

    model = OneStepActorCritic("MlpPolicy", TargetEnv(), online=True, seed=0)
    model.learn(1000, callback=StopAt())
    assert model.num_timesteps == 30


def test_logger_keys(tmp_path):
    model = GAEReinforce("MlpPolicy", TargetEnv(), n_critic_updates=2, seed=0)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(200, log_interval=1)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    train_keys = ["policy_loss", "value_loss", "explained_variance", "std", "n_updates", "entropy_loss", "learning_rate"]
    for key in [f"train/{key}" for key in [*train_keys, "critic_learning_rate"]] + ["rollout/ep_rew_mean", "time/fps"]:
        assert key in header, key


def test_tensorboard_log_name(tmp_path):
    pytest.importorskip("tensorboard")
    Reinforce("MlpPolicy", TargetEnv(), tensorboard_log=str(tmp_path), n_critic_updates=1).learn(50)
    assert (tmp_path / "Reinforce_1").is_dir()


def test_episode_mode_updates_once_per_episode():
    model = Reinforce("MlpPolicy", DummyVecEnv([TargetEnv]), n_episodes=3, n_critic_updates=1, seed=0)
    model.learn(TargetEnv.episode_length * 3 * 4)
    assert model._n_updates == 4
    assert model.rollout_buffer.pos == 3 * TargetEnv.episode_length


def test_online_updates_every_step():
    model = OneStepActorCritic("MlpPolicy", make_vec_env(TargetEnv, n_envs=3), online=True, seed=0)
    model.learn(30)
    assert model._n_updates == 10
