"""Rollout buffers for the policy-gradient family: a fixed number of steps per env, or complete episodes."""

from typing import Any, Literal, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import BaseBuffer

CriticTarget = Literal["lambda_return", "monte_carlo"]
CRITIC_TARGETS: tuple[str, ...] = ("lambda_return", "monte_carlo")


class PGRolloutBufferSamples(NamedTuple):
    """A whole rollout as one batch: observations, actions, values at collection, advantages, critic targets, step indices."""

    observations: th.Tensor | dict[str, th.Tensor]
    actions: th.Tensor
    old_values: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    episode_steps: th.Tensor


class PGRolloutBuffer(BaseBuffer):
    """
    Rollout buffer for REINFORCE with a baseline and one-step actor-critic.

    Unlike SB3's ``RolloutBuffer`` it need not be full to be read: in episode mode it holds as many
    steps as the episodes took, growing its storage when needed; in fixed-steps mode it holds
    ``buffer_size`` steps per env, like SB3's. It also records each step's index in its episode
    (``t``, for the ``gamma ** t`` factor of Sutton & Barto's pseudocode).

    Advantages are GAE(lambda) (``gae_lambda=1``: Monte-Carlo ``G_t - V(s_t)``; ``gae_lambda=0``:
    the TD error ``r_t + gamma V(s_{t+1}) - V(s_t)``), bootstrapped with ``last_values`` where the
    rollout cuts an episode. The critic's target ``returns`` is either the lambda-return
    ``advantages + values`` (SB3's choice) or the Monte-Carlo return ``G_t`` whatever ``gae_lambda``
    (Spinning Up's VPG; the two are equal when ``gae_lambda=1``).

    Time limits are handled before the data arrive here: the algorithm adds ``gamma * V(terminal_obs)``
    to the reward of a truncated step, as SB3 does, and marks the step done.

    :param buffer_size: Steps per env (fixed-steps mode), or the initial storage (``growable=True``)
    :param observation_space: Observation space
    :param action_space: Action space
    :param device: PyTorch device
    :param gamma: Discount factor
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator.
        Equivalent to classic advantage when set to 1.
    :param n_envs: Number of parallel environments
    :param critic_target: ``"lambda_return"`` or ``"monte_carlo"``, the critic's regression target
    :param growable: Whether the storage grows when full (episode mode)
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    values: np.ndarray
    episode_steps: np.ndarray
    advantages: np.ndarray
    returns: np.ndarray

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gamma: float = 0.99,
        gae_lambda: float = 1.0,
        n_envs: int = 1,
        critic_target: CriticTarget = "lambda_return",
        growable: bool = False,
    ):
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=n_envs)
        if critic_target not in CRITIC_TARGETS:
            raise ValueError(f"critic_target={critic_target!r} is invalid: accepted values are {CRITIC_TARGETS}")
        self.gamma = gamma
        self.gae_lambda = gae_lambda
        self.critic_target = critic_target
        self.growable = growable
        self._allocate(buffer_size)

    def _allocate(self, capacity: int) -> None:
        shape = (capacity, self.n_envs)
        self._allocate_observations(shape)
        self.actions = np.zeros((*shape, self.action_dim), dtype=self.action_space.dtype)
        self.rewards = np.zeros(shape, dtype=np.float32)
        self.episode_starts = np.zeros(shape, dtype=np.float32)
        self.values = np.zeros(shape, dtype=np.float32)
        self.episode_steps = np.zeros(shape, dtype=np.int64)
        self.advantages = np.zeros(shape, dtype=np.float32)
        self.returns = np.zeros(shape, dtype=np.float32)
        self.buffer_size = capacity

    def _allocate_observations(self, shape: tuple[int, int]) -> None:
        self.observations = np.zeros((*shape, *self.obs_shape), dtype=self.observation_space.dtype)

    def _grow(self) -> None:
        # reset() only rewinds pos: the arrays are overwritten step by step, never zeroed again
        old = {name: getattr(self, name) for name in ("observations", "actions", "rewards", "episode_starts", "values")}
        old["episode_steps"] = self.episode_steps
        self._allocate(2 * self.buffer_size)
        for name, array in old.items():
            if isinstance(array, dict):
                for key, part in array.items():
                    getattr(self, name)[key][: len(part)] = part
            else:
                getattr(self, name)[: len(array)] = array

    def add(  # type: ignore[override]
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
        episode_step: np.ndarray,
    ) -> None:
        """
        :param obs: Observation
        :param action: Action
        :param reward: Reward (``gamma * V(terminal_obs)`` is added on time-limit truncation, by the algorithm)
        :param episode_start: Start of episode signal.
        :param episode_step: index of the step in its episode (0 at the first step)

        The values of the rollout's steps are set at once afterwards (``set_values``).
        """
        if self.pos == self.buffer_size:
            if not self.growable:
                raise RuntimeError(f"PGRolloutBuffer is full ({self.buffer_size} steps per env)")
            self._grow()
        self._store_obs(obs)
        self.actions[self.pos] = action.reshape((self.n_envs, self.action_dim))
        self.rewards[self.pos] = reward
        self.episode_starts[self.pos] = episode_start
        self.episode_steps[self.pos] = episode_step
        self.pos += 1
        self.full = self.pos == self.buffer_size

    def add_episode(
        self, obs: np.ndarray | dict[str, np.ndarray], actions: np.ndarray, rewards: np.ndarray, episode_steps: np.ndarray
    ) -> None:
        """
        Add one complete episode, or its remaining steps, as a block (a buffer of one env column: episode mode with
        several envs, where each env's episode is gathered on its own and enters the buffer once it is complete).

        :param obs: the episode's observations, ``(length, *obs_shape)`` (a dict of such arrays for a Dict space)
        :param actions: its actions, ``(length, action_dim)``
        :param rewards: its rewards, ``(length,)``
        :param episode_steps: the index of each step in its episode
        """
        if self.n_envs != 1:
            raise RuntimeError(f"add_episode fills a buffer of one env column, this one has n_envs={self.n_envs}")
        length = len(rewards)
        while self.pos + length > self.buffer_size:
            if not self.growable:
                raise RuntimeError(f"{type(self).__name__} is full ({self.buffer_size} steps per env)")
            self._grow()
        block = slice(self.pos, self.pos + length)
        self._store_obs_block(block, obs, length)
        self.actions[block, 0] = actions.reshape(length, self.action_dim)
        self.rewards[block, 0] = rewards
        self.episode_starts[block, 0] = 0.0
        self.episode_starts[self.pos, 0] = 1.0
        self.episode_steps[block, 0] = episode_steps
        self.pos += length
        self.full = self.pos == self.buffer_size

    def _store_obs(self, obs: Any) -> None:
        if isinstance(self.observation_space, spaces.Discrete):
            obs = obs.reshape((self.n_envs, *self.obs_shape))
        self.observations[self.pos] = obs

    def _store_obs_block(self, block: slice, obs: Any, length: int) -> None:
        self.observations[block, 0] = np.asarray(obs).reshape(length, *self.obs_shape)

    def observations_batch(self) -> np.ndarray:
        """The observations of the rollout so far as one batch, step-major (row ``step * n_envs + env``)."""
        return self.observations[: self.pos].reshape(self.pos * self.n_envs, *self.obs_shape)

    def set_values(self, values: np.ndarray) -> None:
        """
        Set the values of every step of the rollout so far (one critic pass over ``observations_batch()``).

        :param values: ``pos * n_envs`` state values, in the order of ``observations_batch()``
        """
        self.values[: self.pos] = values.reshape(self.pos, self.n_envs)

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        """
        Post-processing step: GAE(lambda) advantages and the critic's targets.

        :param last_values: state value estimation for the observation after the last step (one for each env);
            used only where the rollout cut an episode
        :param dones: if the last step was a terminal step (one bool for each env).
        """
        n = self.pos
        last_values_np = last_values.cpu().numpy().reshape(self.n_envs).astype(np.float32)
        if n == 1 and self.gae_lambda == 0.0 and self.critic_target == "lambda_return":
            # A one-step rollout (the online actor-critic's every step): the TD error, without the general case's arrays
            next_non_terminal_1 = 1.0 - dones.astype(np.float32)
            self.advantages[0] = self.rewards[0] + self.gamma * last_values_np * next_non_terminal_1 - self.values[0]
            self.returns[0] = self.advantages[0] + self.values[0]
            return
        # next_non_terminal[t] is 0 where step t ended its episode (termination or truncation)
        next_non_terminal = np.empty((n, self.n_envs), dtype=np.float32)
        next_non_terminal[:-1] = 1.0 - self.episode_starts[1:n]
        next_non_terminal[-1] = 1.0 - dones.astype(np.float32)
        next_values = np.empty((n, self.n_envs), dtype=np.float32)
        next_values[:-1] = self.values[1:n]
        next_values[-1] = last_values_np
        deltas = self.rewards[:n] + self.gamma * next_values * next_non_terminal - self.values[:n]
        decay = self.gamma * self.gae_lambda * next_non_terminal
        monte_carlo = self.critic_target == "monte_carlo" and self.gae_lambda != 1.0

        if self.gae_lambda == 0.0 and not monte_carlo:
            # TD(0): the advantages are the TD errors, with no recursion (the online actor-critic's every step)
            self.advantages[:n] = deltas
            self.returns[:n] = deltas + self.values[:n]
            return
        last_gae_lam = np.zeros(self.n_envs, dtype=np.float32)
        last_return = last_values_np
        for step in reversed(range(n)):
            last_gae_lam = deltas[step] + decay[step] * last_gae_lam
            self.advantages[step] = last_gae_lam
            if monte_carlo:
                last_return = self.rewards[step] + self.gamma * next_non_terminal[step] * last_return
                self.returns[step] = last_return
        if not monte_carlo:
            # TD(lambda) estimator: advantages + values (equal to G_t for gae_lambda=1)
            self.returns[:n] = self.advantages[:n] + self.values[:n]

    def get(self) -> PGRolloutBufferSamples:  # type: ignore[override]
        """
        :return: the whole rollout as one batch (steps of all envs flattened together)
        """
        n = self.pos * self.n_envs

        def flat(array: np.ndarray) -> th.Tensor:
            return th.as_tensor(array[: self.pos].reshape(n, *array.shape[2:]), device=self.device)

        return PGRolloutBufferSamples(
            observations=self._observations_tensor(),
            actions=flat(self.actions.astype(np.float32, copy=False)),
            old_values=flat(self.values),
            advantages=flat(self.advantages),
            returns=flat(self.returns),
            episode_steps=flat(self.episode_steps),
        )

    def _observations_tensor(self) -> th.Tensor:
        return _as_float_if_box(th.as_tensor(self.observations_batch(), device=self.device), self.observation_space)

    def _get_samples(self, batch_inds: np.ndarray, env=None):  # type: ignore[no-untyped-def]
        raise NotImplementedError("PGRolloutBuffer is read whole with get()")


def _as_float_if_box(observations: th.Tensor, space: spaces.Space) -> th.Tensor:
    """What the policy's preprocessing does first to a Box observation (images are divided by 255 afterwards there),
    done once for the update's many passes; the other spaces are one-hot encoded or cast by the preprocessing."""
    return observations.float() if isinstance(space, spaces.Box) else observations


class PGDictRolloutBuffer(PGRolloutBuffer):
    """
    :class:`PGRolloutBuffer` for Dict observations (SB3's ``DictRolloutBuffer`` to its ``RolloutBuffer``): the
    observations are a dict of arrays, one per key of the space; everything else is the same.

    :param buffer_size: Steps per env (fixed-steps mode), or the initial storage (``growable=True``)
    :param observation_space: Observation space (a ``spaces.Dict``)
    :param action_space: Action space
    :param device: PyTorch device
    :param gamma: Discount factor
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator.
        Equivalent to classic advantage when set to 1.
    :param n_envs: Number of parallel environments
    :param critic_target: ``"lambda_return"`` or ``"monte_carlo"``, the critic's regression target
    :param growable: Whether the storage grows when full (episode mode)
    """

    observation_space: spaces.Dict
    obs_shape: dict[str, tuple[int, ...]]  # type: ignore[assignment]
    observations: dict[str, np.ndarray]  # type: ignore[assignment]

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gamma: float = 0.99,
        gae_lambda: float = 1.0,
        n_envs: int = 1,
        critic_target: CriticTarget = "lambda_return",
        growable: bool = False,
    ):
        if not isinstance(observation_space, spaces.Dict):
            raise ValueError(
                f"observation space {observation_space} is invalid for PGDictRolloutBuffer: expected a spaces.Dict "
                "(PGRolloutBuffer stores the others)"
            )
        super().__init__(
            buffer_size, observation_space, action_space, device, gamma, gae_lambda, n_envs, critic_target, growable
        )

    def _allocate_observations(self, shape: tuple[int, int]) -> None:
        self.observations = {
            key: np.zeros((*shape, *obs_shape), dtype=self.observation_space.spaces[key].dtype)
            for key, obs_shape in self.obs_shape.items()
        }

    def _store_obs(self, obs: Any) -> None:
        for key, array in self.observations.items():
            # Reshape needed when using multiple envs with discrete observations (SB3's DictRolloutBuffer)
            array[self.pos] = np.asarray(obs[key]).reshape((self.n_envs, *self.obs_shape[key]))

    def _store_obs_block(self, block: slice, obs: Any, length: int) -> None:
        for key, array in self.observations.items():
            array[block, 0] = np.asarray(obs[key]).reshape(length, *self.obs_shape[key])

    def observations_batch(self) -> dict[str, np.ndarray]:  # type: ignore[override]
        """The observations of the rollout so far as one batch of each key, step-major (row ``step * n_envs + env``)."""
        n = self.pos * self.n_envs
        return {key: array[: self.pos].reshape(n, *self.obs_shape[key]) for key, array in self.observations.items()}

    def _observations_tensor(self) -> dict[str, th.Tensor]:  # type: ignore[override]
        return {
            key: _as_float_if_box(th.as_tensor(array, device=self.device), self.observation_space.spaces[key])
            for key, array in self.observations_batch().items()
        }
