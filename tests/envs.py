"""Hand-made environments with known rewards, for closed-form checks and quick learning tests."""

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback


class CountingEnv(gym.Env):
    """
    The observation is the step index ``t`` of the episode, the reward of step ``t`` is ``t + 1`` whatever
    the action; the episode terminates after ``episode_length`` steps when ``terminate=True`` (else it
    runs forever: wrap it in a ``TimeLimit`` to truncate it).
    """

    def __init__(self, episode_length: int = 5, terminate: bool = True, discrete: bool = False):
        self.episode_length = episode_length
        self.terminate = terminate
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Discrete(2) if discrete else spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.array([self.t], dtype=np.float32), {}

    def step(self, action):
        reward = float(self.t + 1)
        self.t += 1
        terminated = self.terminate and self.t >= self.episode_length
        return np.array([self.t], dtype=np.float32), reward, terminated, False, {}


class TargetEnv(gym.Env):
    """
    A continuous task that a random policy fails: observe a target ``s`` in [-1, 1], act ``a``, get
    ``-(a - s)^2``; 10 steps an episode. A Gaussian policy with mean 0 and std 1 scores about -13 an
    episode; a good one scores close to 0 (its mean must follow ``s`` and its std shrink).
    """

    episode_length = 10

    def __init__(self):
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.t = 0
        self.target = np.zeros(1, dtype=np.float32)

    def _new_target(self) -> np.ndarray:
        self.target = self.np_random.uniform(-1.0, 1.0, size=1).astype(np.float32)
        return self.target.copy()

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._new_target(), {}

    def step(self, action):
        reward = -float(np.sum((np.asarray(action) - self.target) ** 2))
        self.t += 1
        return self._new_target(), reward, self.t >= self.episode_length, False, {}


class RandomLengthEnv(gym.Env):
    """
    Episodes of a random length, uniform in ``1..max_length`` (drawn at reset from the env's seed), a reward
    of 1 a step: the return is the length, of mean ``(max_length + 1) / 2``. Evaluating several envs at once
    and counting the first episodes to end would over-count short ones.
    """

    def __init__(self, max_length: int = 20):
        self.max_length = max_length
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.t = self.length = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.length = 0, int(self.np_random.integers(1, self.max_length + 1))
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, dtype=np.float32), 1.0, self.t >= self.length, False, {}


class InterruptAt(BaseCallback):
    """A callback (by import path in a config: ``envs.InterruptAt``, with ``--trust envs``) that raises
    KeyboardInterrupt at a step, as Ctrl-C."""

    def __init__(self, at_step: int = 100):
        super().__init__()
        self.at_step = at_step

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.at_step:
            raise KeyboardInterrupt
        return True


class SpaceEnv(gym.Env):
    """
    Any observation space with a Box or Discrete action space: observations are samples of the space (from the
    env's seed), ``episode_length`` steps an episode (terminated), a reward that depends on the action only
    (``-|a|^2`` for a Box, ``1`` for action 0 of a Discrete): for the wiring of every space, not for learning.
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, episode_length: int = 8):
        self.observation_space = observation_space
        self.action_space = action_space
        self.episode_length = episode_length
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.observation_space.seed(int(self.np_random.integers(2**31)))
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        self.t += 1
        reward = -float(np.sum(np.square(action))) if isinstance(self.action_space, spaces.Box) else float(int(action) == 0)
        return self.observation_space.sample(), reward, self.t >= self.episode_length, False, {}
