"""Config entries of the algorithms: read a zoo-format entry of a named algorithm and build its env and model.

The files in ``zoo_configs/`` (shipped inside the package as ``sb3_hopper.zoo_configs``) follow rl_zoo3's
format: one file per algorithm of :mod:`sb3_hopper.registry`, one entry per env id. Values are parsed and
checked by :mod:`sb3_hopper.common.config` (no code from a config file is executed). The switches of a
run that are not YAML keys (VecEnv backend, EnvPool threads, SAC engine, torch device) are a
:class:`RunOptions`, given when the env or the model is built.
"""

import difflib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecNormalize

from sb3_hopper import registry
from sb3_hopper.common.checks import cut, shown
from sb3_hopper.common.config import (
    ConfigError,
    _check_value,
    _class_specs,
    check_budget,
    check_normalize,
    check_size,
    check_trusted,
    constructor_parameters,
    parse_kwargs,
    read_config,
)
from sb3_hopper.common.vec_env import make_vec_env
from sb3_hopper.registry import Algo

# rl_zoo3's exploration noise of the off-policy classes (``noise_type`` and ``noise_std``, its keys for DDPG and TD3):
# the class of each type, made once the env's action space is known
NOISE_TYPES: dict[str, Callable[..., ActionNoise]] = {
    "normal": NormalActionNoise,
    "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise,
}
NOISE_KEYS = ("noise_type", "noise_std")


@dataclass(frozen=True)
class RunOptions:
    """
    How a run executes, apart from what its entry says.

    :param vec_env: the VecEnv backend of its envs (``sb3_hopper.common.vec_env.VEC_ENVS``)
    :param num_threads: EnvPool's stepping threads (``vec_env="envpool"`` only; None: EnvPool's default)
    :param engine: the engine of a SAC entry, ``"sb3"`` (``ReportSAC``) or ``"sbx"`` (``ReportSBXSAC``)
    :param device: the torch device of the model (SB3's ``"auto"``: a GPU where there is one)
    """

    vec_env: str = "dummy"
    num_threads: int | None = None
    engine: str = "sb3"
    device: str = "auto"


def config_dir() -> Path:
    """The folder of the packaged zoo configs."""
    return Path(str(resources.files("sb3_hopper.zoo_configs")))


def check_algo(algo: str) -> Algo:
    """The record of ``algo``, or a ConfigError listing the names with a config entry (the closest as a suggestion)."""
    try:
        return registry.get(algo, registry.ENTRY_NAMES)
    except ValueError as error:
        raise ConfigError(str(error)) from None


def config_path(algo: str) -> Path:
    """The packaged config file of ``algo``."""
    return config_dir() / f"{check_algo(algo).config}.yml"


@dataclass
class ZooEntry:
    """One checked config entry: how to build the env, the model's constructor arguments, the budget."""

    algo: str
    env_id: str
    source: str
    n_timesteps: int
    policy: str
    n_envs: int
    # The constructor arguments; and rl_zoo3's noise_type / noise_std, kept as rl_zoo3 keeps them until the env is
    # built, where make_model makes them the model's action_noise
    hyperparams: dict[str, Any]
    normalize: dict[str, Any] | None = None
    env_wrapper: list[tuple[Any, dict[str, Any]]] = field(default_factory=list)
    callback: list[tuple[Any, dict[str, Any]]] = field(default_factory=list)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    frame_stack: int | None = None
    raw: dict[str, Any] = field(default_factory=dict)

    def record(self, options: RunOptions = RunOptions()) -> Algo:
        """The registry's record that runs this entry with ``options`` (a SAC entry: the one of its engine)."""
        return registry.on_engine(self.algo, options.engine)

    def algo_class(self, options: RunOptions = RunOptions()) -> type[BaseAlgorithm]:
        """The class that trains this entry (a SAC entry: ``ReportSAC``, or ``ReportSBXSAC`` on the ``"sbx"`` engine)."""
        return self.record(options).algo_class

    def _wrapper(self) -> Callable[[gym.Env], gym.Env] | None:
        if not self.env_wrapper:
            return None

        def wrap(env: gym.Env) -> gym.Env:
            for wrapper_class, kwargs in self.env_wrapper:
                env = wrapper_class(env, **kwargs)
            return env

        return wrap

    def make_env(
        self,
        seed: int | None = None,
        n_envs: int | None = None,
        training: bool = True,
        normalize: bool = True,
        options: RunOptions = RunOptions(),
    ) -> VecEnv:
        """
        The VecEnv of this entry: wrappers, frame stacking and ``VecNormalize`` as configured, on the
        VecEnv backend of ``options`` (``"dummy"``, ``"subproc"`` or ``"envpool"``).

        :param seed: seed of the first env
        :param n_envs: number of envs (default: the entry's)
        :param training: False for an evaluation env (``VecNormalize`` frozen, rewards not normalised)
        :param normalize: False to leave out ``VecNormalize`` (to load saved statistics instead)
        :param options: the run's backend and EnvPool threads
        """
        env: VecEnv = make_vec_env(
            self.env_id,
            n_envs=n_envs or self.n_envs,
            seed=seed,
            vec_env=options.vec_env,
            env_kwargs=self.env_kwargs,
            wrapper_class=self._wrapper(),
            num_threads=options.num_threads,
        )
        if self.frame_stack:
            env = VecFrameStack(env, self.frame_stack)
        if self.normalize is not None and normalize:
            kwargs = dict(self.normalize)
            if not training:
                kwargs["norm_reward"] = False
            env = VecNormalize(env, training=training, **kwargs)
        return env

    def make_callbacks(self) -> list[BaseCallback]:
        """The entry's ``callback`` list, built."""
        return [callback_class(**kwargs) for callback_class, kwargs in self.callback]

    def make_model(self, env: VecEnv | None = None, options: RunOptions = RunOptions(), **kwargs: Any) -> BaseAlgorithm:
        """Construct the model on the engine and device of ``options``; ``kwargs`` (seed, verbose, ...) override the entry."""
        if env is None:
            env = self.make_env(kwargs.get("seed"), options=options)
        hyperparams = {key: value for key, value in self.hyperparams.items() if key not in NOISE_KEYS}
        if self.hyperparams.get("noise_type") is not None:
            hyperparams["action_noise"] = self._action_noise(env)
        return self.algo_class(options)(self.policy, env, **{"device": options.device, **hyperparams, **kwargs})

    def _action_noise(self, env: VecEnv) -> ActionNoise:
        """rl_zoo3's ``noise_type`` / ``noise_std`` as the action noise of ``env``'s actions (as its ``ExperimentManager``)."""
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ConfigError(f"noise_type={self.hyperparams['noise_type']!r} needs Box actions: {self.env_id} has "
                              f"{env.action_space}")  # fmt: skip
        n_actions = env.action_space.shape[0]
        noise_class = NOISE_TYPES[self.hyperparams["noise_type"]]
        return noise_class(mean=np.zeros(n_actions), sigma=self.hyperparams["noise_std"] * np.ones(n_actions))


def _parsed(value: Any, key: str, where: str) -> dict[str, Any]:
    """:func:`~sb3_hopper.common.config.parse_kwargs`, its error naming the entry."""
    try:
        return parse_kwargs(value, key)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None


def _noise(entry: dict[str, Any], parameters: dict[str, Any], name: str, where: str) -> dict[str, Any]:
    """
    rl_zoo3's ``noise_type`` and ``noise_std``, popped from ``entry`` and checked: kept as rl_zoo3 keeps them until the
    env is built (:meth:`ZooEntry.make_model` makes them the model's ``action_noise``), or none.
    """
    noise_type, noise_std = (entry.pop(key, None) for key in NOISE_KEYS)
    if noise_type is None:
        if noise_std is not None:  # rl_zoo3 would pass it on to the class, which takes no noise_std
            raise ConfigError(f"{where}: noise_std={shown(noise_std)} is given without a noise_type: give both or neither")
        return {}
    if "action_noise" not in parameters:
        raise ConfigError(f"{where}: noise_type={shown(noise_type)} is invalid: {name} takes no action_noise")
    if noise_type not in NOISE_TYPES:
        raise ConfigError(f"{where}: noise_type={shown(noise_type)} is invalid: accepted are {', '.join(NOISE_TYPES)}")
    if isinstance(noise_std, bool) or not isinstance(noise_std, (int, float)) or not 0 < noise_std < float("inf"):
        raise ConfigError(f"{where}: noise_std={shown(noise_std)} is invalid: expected a number > 0 with noise_type")
    return {"noise_type": noise_type, "noise_std": noise_std}


def load_entry(
    algo: str,
    env_id: str,
    config: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    trusted: Sequence[str] = (),
    engine: str = "sb3",
) -> ZooEntry:
    """
    Read and check the entry of ``env_id`` for ``algo``.

    :param algo: algorithm name (a record of :mod:`sb3_hopper.registry` with a config entry)
    :param env_id: Gymnasium env id, the entry's key
    :param config: a YAML file in zoo format (default: the packaged file of ``algo``)
    :param overrides: keys that replace or add to the entry (``-p key=value`` on the command line)
    :param trusted: packages whose classes ``env_wrapper`` and ``callback`` may name (a package and every module
        under it), besides the modules of ``TRUSTED_MODULES``
    :param engine: the SAC engine whose class checks the hyperparameters of a SAC entry (``"sbx"``: ``ReportSBXSAC``,
        which takes SBX's arguments such as ``weight_init``); other entries ignore it
    :return: the checked entry
    :raises ConfigError: no entry for ``env_id`` (the error lists the entries), an unknown
        hyperparameter, a string where a number belongs, a malformed ``policy_kwargs``, a budget that is not a
        whole number >= 1, ``normalize`` arguments ``VecNormalize`` has no meaning for, an import path outside
        ``TRUSTED_MODULES`` and ``trusted``, a ``noise_type`` for a class without action noise or of a type rl_zoo3
        does not make...
    """
    cls = registry.on_engine(check_algo(algo).name, engine).algo_class
    trusted = check_trusted(trusted)
    path = Path(config) if config is not None else config_path(algo)
    data = read_config(path)
    if not isinstance(env_id, str) or env_id not in data:
        available = cut(", ".join(map(str, data)))
        raise ConfigError(f"no entry for {shown(env_id)} in {shown(str(path))}: available entries are {available}")
    where = f"{algo} entry {shown(env_id)} of {shown(str(path))}"
    if not isinstance(data[env_id], (dict, type(None))):
        raise ConfigError(f"{where} is {shown(data[env_id])}: expected a mapping of keys to values")
    raw = dict(data[env_id] or {})
    raw.update(overrides or {})
    for key, value in raw.items():
        if not isinstance(key, str):  # YAML's 1: or null: (difflib's suggestion would fail on it)
            raise ConfigError(f"{where}: the key {shown(key)} is not a name: expected a hyperparameter such as gamma")
        check_size(key, value, where)

    entry = dict(raw)
    n_timesteps = check_budget(entry.pop("n_timesteps", None), where)
    n_envs = entry.pop("n_envs", 1)
    if not isinstance(n_envs, int) or isinstance(n_envs, bool) or n_envs < 1:
        raise ConfigError(f"{where}: n_envs={shown(n_envs)} is invalid: expected an integer >= 1")
    policy = entry.pop("policy", "MlpPolicy")
    if not isinstance(policy, str):
        raise ConfigError(f"{where}: policy={shown(policy)} is invalid: expected a policy name such as 'MlpPolicy'")
    aliases = sorted(getattr(cls, "policy_aliases", {}))
    if aliases and policy not in aliases:  # else SB3's "Policy Foo unknown", at the model's construction
        raise ConfigError(f"{where}: policy={shown(policy)} is invalid: {cls.__name__} accepts {', '.join(aliases)}")
    normalize_value = entry.pop("normalize", False)
    normalize: dict[str, Any] | None
    if normalize_value is True:
        normalize = {}
    elif normalize_value is False or normalize_value is None:
        normalize = None
    else:
        normalize = check_normalize(_parsed(normalize_value, "normalize", where), where)
    frame_stack = entry.pop("frame_stack", None)
    if frame_stack is not None and (not isinstance(frame_stack, int) or isinstance(frame_stack, bool) or frame_stack < 1):
        raise ConfigError(f"{where}: frame_stack={shown(frame_stack)} is invalid: expected an integer >= 1 or null")
    env_kwargs = entry.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{where}: env_kwargs={shown(env_kwargs)} is malformed: expected a mapping")
    for key in env_kwargs:
        if not (isinstance(key, str) and key.isidentifier()):
            raise ConfigError(f"{where}: env_kwargs has the key {shown(key)}: expected keyword names")
    env_wrapper = _class_specs(entry.pop("env_wrapper", None), "env_wrapper", trusted)
    callback = _class_specs(entry.pop("callback", None), "callback", trusted)

    parameters = constructor_parameters(cls)
    hyperparams: dict[str, Any] = _noise(entry, parameters, cls.__name__, where)
    for key, value in entry.items():
        if key not in parameters:
            close = difflib.get_close_matches(key, parameters, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            reason = getattr(cls, "refused_arguments", {}).get(key)
            if reason is not None:  # an SB3 argument this class does not take, and why
                hint = f": {reason}"
            raise ConfigError(f"{where}: unknown hyperparameter {shown(key)} for {cls.__name__}{hint}")
        if key == "policy_kwargs":
            hyperparams[key] = _parsed(value, key, where)
        else:
            hyperparams[key] = _check_value(key, value, parameters[key].default, where)
    return ZooEntry(
        algo=algo,
        env_id=env_id,
        source=str(path),
        n_timesteps=n_timesteps,
        policy=policy,
        n_envs=n_envs,
        hyperparams=hyperparams,
        normalize=normalize,
        env_wrapper=env_wrapper,
        callback=callback,
        env_kwargs=env_kwargs,
        frame_stack=frame_stack,
        raw=raw,
    )
