"""VecEnv backends: SB3's ``DummyVecEnv`` / ``SubprocVecEnv``, or an SB3 ``VecEnv`` over EnvPool (C++ batched envs)."""

import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from sb3_hopper.common.extras import install_command, require

VEC_ENVS: tuple[str, ...] = ("dummy", "subproc", "envpool")
ENVPOOL_INSTALL = install_command("envpool")


def _import_envpool() -> Any:
    return require("envpool", "envpool", "vec_env='envpool' (Linux x86-64)")


class EnvPoolVecEnv(VecEnv):
    """
    An SB3 ``VecEnv`` over an EnvPool batch of environments (``envpool.make(..., env_type="gymnasium")``).

    It gives SB3 what SB3's own VecEnvs give, where EnvPool differs:

    * Auto-reset on the same step: EnvPool resets a finished env at its *next* step (ignoring that
      step's action, reward 0). Here a finished env is reset at once, the first observation of its
      new episode is returned, the last one of the old episode is in ``info["terminal_observation"]``,
      and ``info["TimeLimit.truncated"]`` is ``truncated and not terminated``, as ``DummyVecEnv`` does.
    * Episode statistics: ``info["episode"] = {"r", "l", "t"}`` at each episode's end, as SB3's ``Monitor``
      writes them, so the logger's ``rollout/ep_rew_mean`` and ``evaluate_policy`` work;
      ``env_is_wrapped(Monitor)`` answers True.
    * Seeding: ``seed(s)`` rebuilds the pool with ``seed=s`` at the next ``reset()`` (EnvPool seeds env
      ``i`` from ``s`` and ``i``), so the same seed gives the same episodes. The random streams are
      EnvPool's, not gymnasium's: with reset noise the initial states differ from gymnasium's.

    One ``step`` runs every env (EnvPool's synchronous mode, ``batch_size = num_envs``) on
    ``num_threads`` threads.

    :param env_id: An EnvPool task id (``envpool.list_all_envs()``), e.g. ``"Hopper-v4"``
    :param num_envs: Number of environments
    :param seed: Seed of the pool (default: EnvPool's)
    :param num_threads: Threads stepping the envs (default: EnvPool's, one per env up to the CPU count)
    :param env_kwargs: Keyword arguments of the task (``reset_noise_scale``, ``max_episode_steps``, ...)
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        seed: int | None = None,
        num_threads: int | None = None,
        env_kwargs: dict[str, Any] | None = None,
    ):
        envpool = _import_envpool()
        if env_id not in envpool.list_all_envs():
            raise ValueError(f"env_id={env_id!r} is not an EnvPool task: accepted values are envpool.list_all_envs()")
        if num_threads is not None and num_threads < 1:
            raise ValueError(f"num_threads={num_threads!r} is invalid: expected a positive int or None")
        self.env_id = env_id
        self.num_threads = num_threads
        self.env_kwargs = dict(env_kwargs or {})
        self._envpool = envpool
        self._n_envs = num_envs
        self.pool = self._make_pool(seed)
        self._actions: np.ndarray | None = None
        self._episode_returns = np.zeros(num_envs)
        self._episode_lengths = np.zeros(num_envs, dtype=np.int64)
        self._t_start = time.time()
        self.render_mode = None
        super().__init__(num_envs, self.pool.observation_space, self.pool.action_space)
        self._pending_seed: int | None = None

    def _make_pool(self, seed: int | None) -> Any:
        kwargs: dict[str, Any] = dict(self.env_kwargs)
        if seed is not None:
            kwargs["seed"] = int(seed)
        if self.num_threads is not None:
            kwargs["num_threads"] = self.num_threads
        return self._envpool.make(self.env_id, env_type="gymnasium", num_envs=self._n_envs, **kwargs)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Rebuild the pool with this seed at the next ``reset()`` (env ``i`` gets EnvPool's seed ``seed + i``)."""
        if seed is None:
            return [None] * self.num_envs
        self._pending_seed = int(seed)
        return [int(seed) + idx for idx in range(self.num_envs)]

    def reset(self) -> VecEnvObs:
        """Reset every env (rebuilding the pool first when ``seed()`` was called) and return the observations."""
        if self._pending_seed is not None:
            self.pool.close()
            self.pool = self._make_pool(self._pending_seed)
            self._pending_seed = None
        obs, _ = self.pool.reset()
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for ``step_wait``."""
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        """Step every env; reset the finished ones at once (SB3's convention)."""
        obs, rewards, terminated, truncated, _ = self.pool.step(np.asarray(self._actions, dtype=self.action_space.dtype))
        self._episode_returns += rewards
        self._episode_lengths += 1
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            done_ids = np.flatnonzero(dones)
            elapsed = round(time.time() - self._t_start, 6)
            for idx in done_ids:
                infos[idx] = {
                    "terminal_observation": obs[idx].copy(),
                    "TimeLimit.truncated": bool(truncated[idx] and not terminated[idx]),
                    "episode": {"r": float(self._episode_returns[idx]), "l": int(self._episode_lengths[idx]), "t": elapsed},
                }
            reset_obs, _ = self.pool.reset(done_ids.astype(np.int32))
            obs[done_ids] = reset_obs
            self._episode_returns[done_ids] = 0.0
            self._episode_lengths[done_ids] = 0
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the pool."""
        self.pool.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes of this VecEnv (EnvPool has no per-env Python objects): the same value for every index."""
        if attr_name == "render_mode":
            return [None] * len(self._get_indices(indices))
        if attr_name == "spec":
            return [self.pool.spec] * len(self._get_indices(indices))
        raise AttributeError(f"EnvPoolVecEnv has no per-env attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Not supported: EnvPool's envs are C++ objects."""
        raise AttributeError(f"EnvPoolVecEnv cannot set the attribute {attr_name!r} of its envs")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        """Not supported: EnvPool's envs are C++ objects."""
        raise AttributeError(f"EnvPoolVecEnv cannot call the method {method_name!r} of its envs")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """True for SB3's ``Monitor`` (this VecEnv writes its episode statistics), False otherwise."""
        return [wrapper_class is Monitor] * len(self._get_indices(indices))

    def _get_indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)


def make_vec_env(
    env_id: str,
    n_envs: int = 1,
    seed: int | None = None,
    vec_env: str = "dummy",
    env_kwargs: dict[str, Any] | None = None,
    wrapper_class: Callable[[gym.Env], gym.Env] | None = None,
    num_threads: int | None = None,
) -> VecEnv:
    """
    A VecEnv of ``n_envs`` copies of ``env_id`` on one of three backends, each env's episodes recorded for the logger.

    :param env_id: The environment id
    :param n_envs: Number of environments
    :param seed: Seed of the first env (the others get ``seed + i``)
    :param vec_env: ``"dummy"`` (SB3's ``DummyVecEnv``, the default), ``"subproc"`` (``SubprocVecEnv``)
        or ``"envpool"`` (``EnvPoolVecEnv``, needs the ``envpool`` extra)
    :param env_kwargs: Keyword arguments of the environment (for EnvPool: of its task)
    :param wrapper_class: A gymnasium wrapper of each env (not with EnvPool, whose envs are C++ objects)
    :param num_threads: EnvPool's stepping threads (default: EnvPool's); only with ``vec_env="envpool"``
    :return: The VecEnv
    """
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env={vec_env!r} is invalid: accepted values are {VEC_ENVS}")
    if vec_env == "envpool":
        if wrapper_class is not None:
            raise ValueError(f"wrapper_class={wrapper_class!r} cannot wrap EnvPool's envs: use vec_env='dummy'")
        return EnvPoolVecEnv(env_id, num_envs=n_envs, seed=seed, num_threads=num_threads, env_kwargs=env_kwargs)
    if num_threads is not None:
        raise ValueError(f"num_threads={num_threads!r} is EnvPool's: only accepted with vec_env='envpool'")
    vec_env_cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return sb3_make_vec_env(
        env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, wrapper_class=wrapper_class, vec_env_cls=vec_env_cls
    )
