"""Zoo-format YAML configs: read an entry, check it, and turn it into an env and constructor arguments.

The files in ``zoo_configs/`` (shipped inside the package as ``sb3_hopper.zoo_configs``) follow
rl_zoo3's format: one file per algorithm, one entry per env id. This loader reads the keys our users
rely on and never executes code from a config file: ``policy_kwargs`` and ``normalize`` strings such
as ``dict(net_arch=[64, 64], activation_fn=nn.Tanh)`` go through a restricted parser that accepts
literals, ``dict(...)`` and a list of known torch classes. ``env_wrapper`` and ``callback`` name
classes by their import path (``module.Class``), as in rl_zoo3: those modules are imported.
"""

import ast
import difflib
import importlib
import inspect
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecNormalize
from torch import nn

from sb3_hopper.common.vec_env import make_vec_env
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce
from sb3_hopper.sac import ReportSAC, sac_class

# Algorithm name (config file name, CLI name, rl_zoo3 name) -> class. The variants of one class
# (online one-step actor-critic, fixed-alpha SAC) differ by their config entries.
ALGOS: dict[str, type[BaseAlgorithm]] = {
    "reinforce": Reinforce,
    "gae_reinforce": GAEReinforce,
    "one_step_ac": OneStepActorCritic,
    "one_step_ac_online": OneStepActorCritic,
    "sac_auto": ReportSAC,
    "sac_fixed": ReportSAC,
}
# The report's settings (the entries above) stay as published; sb3-hopper's tuned Hopper settings are
# entries of their own, under the report name + "_tuned" (zoo_configs/*_tuned.yml, docs/results/tuning.md)
REPORT_ALGOS = tuple(ALGOS)
TUNED_ALGOS = tuple(f"{name}_tuned" for name in ("reinforce", "gae_reinforce", "one_step_ac", "one_step_ac_online"))
ALGOS.update({name: ALGOS[name.removesuffix("_tuned")] for name in TUNED_ALGOS})

# Keys of a zoo entry that are not constructor arguments
ZOO_KEYS = ("n_timesteps", "policy", "n_envs", "normalize", "env_wrapper", "callback", "env_kwargs", "frame_stack")
# Keys whose value may be a schedule string 'lin_<initial value>' (linear decay to 0 over training)
SCHEDULE_KEYS = ("learning_rate", "critic_learning_rate")

# The classes a config file may name in policy_kwargs / normalize strings
_ALLOWED_NAMES: dict[str, Any] = {
    f"{prefix}{name}": getattr(nn, name)
    for prefix in ("nn.", "th.nn.", "torch.nn.")
    for name in ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus", "Identity")
}
_ALLOWED_NAMES.update(
    {
        f"{prefix}{name}": getattr(th.optim, name)
        for prefix in ("th.optim.", "torch.optim.", "optim.")
        for name in ("Adam", "AdamW", "RMSprop", "SGD")
    }
)
_CLASS_KEYS = ("activation_fn", "optimizer_class")


class ConfigError(ValueError):
    """A config entry that cannot be used: raised before any environment or model is built."""


class LinearSchedule:
    """``lin_<value>``: the value times the progress remaining (from 1 to 0), as rl_zoo3's linear schedule."""

    def __init__(self, initial_value: float):
        self.initial_value = initial_value

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial_value

    def __repr__(self) -> str:
        return f"LinearSchedule({self.initial_value})"


def config_dir() -> Path:
    """The folder of the packaged zoo configs."""
    return Path(str(resources.files("sb3_hopper.zoo_configs")))


def config_path(algo: str) -> Path:
    """The packaged config file of ``algo``."""
    check_algo(algo)
    return config_dir() / f"{algo}.yml"


def check_algo(algo: str) -> type[BaseAlgorithm]:
    """The class of ``algo``, or a ConfigError listing the names (with the closest as a suggestion)."""
    if algo in ALGOS:
        return ALGOS[algo]
    close = difflib.get_close_matches(algo, ALGOS, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise ConfigError(f"unknown algorithm {algo!r}: available are {', '.join(ALGOS)}.{hint}")


def _dotted_name(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        parent = _dotted_name(node.value)
        return None if parent is None else f"{parent}.{node.attr}"
    return None


def _literal(node: ast.expr, text: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_literal(item, text) for item in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict):
        return {_literal(key, text): _literal(value, text) for key, value in zip(node.keys, node.values, strict=True)}  # type: ignore[arg-type]
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        operand = node.operand
        if isinstance(operand, ast.Constant) and isinstance(operand.value, (int, float)):
            return -operand.value
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {keyword.arg: _literal(keyword.value, text) for keyword in node.keywords}
    name = _dotted_name(node)
    if name in _ALLOWED_NAMES:
        return _ALLOWED_NAMES[name]
    raise ConfigError(
        f"{ast.unparse(node)!r} is not allowed in {text!r}: accepted are numbers, strings, lists, dict(...) "
        f"and the classes {', '.join(sorted(name for name in _ALLOWED_NAMES if name.startswith('nn.')))}, th.optim.*"
    )


def parse_kwargs(text: str | dict[str, Any], key: str = "policy_kwargs") -> dict[str, Any]:
    """
    Parse a ``policy_kwargs``-style value without executing it.

    :param text: a string such as ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"`` or a YAML mapping
    :param key: the config key, for the error message
    :return: the keyword arguments
    """
    if isinstance(text, dict):
        parsed = dict(text)
        for class_key in _CLASS_KEYS:
            if isinstance(parsed.get(class_key), str):
                if parsed[class_key] not in _ALLOWED_NAMES:
                    raise ConfigError(f"{key}: {class_key}={parsed[class_key]!r} is not an accepted class")
                parsed[class_key] = _ALLOWED_NAMES[parsed[class_key]]
        return parsed
    if not isinstance(text, str):
        raise ConfigError(f"{key}={text!r} is malformed: expected a mapping or a string such as 'dict(net_arch=[64, 64])'")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        raise ConfigError(f"{key}={text!r} is malformed: {error.msg}") from None
    value = _literal(tree.body, text)
    if not isinstance(value, dict):
        raise ConfigError(f"{key}={text!r} is malformed: expected dict(...) or {{...}}")
    return value


def _import_class(path: str, key: str) -> Any:
    module_name, _, class_name = path.rpartition(".")
    if not module_name:
        raise ConfigError(f"{key}: {path!r} is not an import path such as 'module.Class'")
    try:
        return getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"{key}: cannot import {path!r} ({error})") from None


def _class_specs(value: Any, key: str) -> list[tuple[Any, dict[str, Any]]]:
    """rl_zoo3's wrapper/callback syntax: a path, a {path: kwargs} mapping, or a list of them."""
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    specs: list[tuple[Any, dict[str, Any]]] = []
    for item in items:
        if isinstance(item, str):
            specs.append((_import_class(item, key), {}))
        elif isinstance(item, dict) and len(item) == 1:
            ((path, kwargs),) = item.items()
            specs.append((_import_class(path, key), dict(kwargs or {})))
        else:
            raise ConfigError(f"{key}={item!r} is malformed: expected 'module.Class' or {{'module.Class': {{kwargs}}}}")
    return specs


def constructor_parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The keyword arguments ``cls`` accepts, following ``**kwargs`` up the class hierarchy."""
    parameters: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        signature = inspect.signature(klass.__init__)  # type: ignore[misc]
        for name, parameter in signature.parameters.items():
            if name not in ("self", "policy", "env") and parameter.kind is not inspect.Parameter.VAR_KEYWORD:
                parameters.setdefault(name, parameter)
        if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.parameters.values()):
            break
    return parameters


def _check_value(key: str, value: Any, default: Any, where: str) -> Any:
    numeric = key in SCHEDULE_KEYS or (isinstance(default, (int, float)) and not isinstance(default, bool))
    if numeric and isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            raise ConfigError(f"{where}: {key}={value!r} is a string where a number belongs: write !!float {value}")
        match = re.fullmatch(r"lin_([-+0-9.eE]+)", value)
        if key in SCHEDULE_KEYS and match is not None:
            return LinearSchedule(float(match.group(1)))
        accepted = "a number or a schedule 'lin_<value>'" if key in SCHEDULE_KEYS else "a number"
        raise ConfigError(f"{where}: {key}={value!r} is a string where {accepted} belongs")
    if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float) and value.is_integer():
        return int(value)  # buffer_size: !!float 1e6
    return value


@dataclass
class ZooEntry:
    """One checked config entry: how to build the env, the model's constructor arguments, the budget."""

    algo: str
    env_id: str
    source: str
    n_timesteps: int
    policy: str
    n_envs: int
    hyperparams: dict[str, Any]
    normalize: dict[str, Any] | None = None
    env_wrapper: list[tuple[Any, dict[str, Any]]] = field(default_factory=list)
    callback: list[tuple[Any, dict[str, Any]]] = field(default_factory=list)
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    frame_stack: int | None = None
    raw: dict[str, Any] = field(default_factory=dict)
    vec_env: str = "dummy"  # the VecEnv backend (sb3_hopper.common.vec_env.VEC_ENVS); not a YAML key
    num_threads: int | None = None  # EnvPool's stepping threads (vec_env="envpool" only)
    sac_backend: str = "sb3"  # the engine of the SAC entries: "sb3" (ReportSAC) or "sbx" (ReportSBXSAC); not a YAML key

    @property
    def algo_class(self) -> type[BaseAlgorithm]:
        """The class that trains this entry (a SAC entry: ``ReportSAC``, or ``ReportSBXSAC`` with ``sac_backend="sbx"``)."""
        if ALGOS[self.algo] is ReportSAC:
            return sac_class(self.sac_backend)
        return ALGOS[self.algo]

    def _wrapper(self) -> Callable[[gym.Env], gym.Env] | None:
        if not self.env_wrapper:
            return None

        def wrap(env: gym.Env) -> gym.Env:
            for wrapper_class, kwargs in self.env_wrapper:
                env = wrapper_class(env, **kwargs)
            return env

        return wrap

    def make_env(
        self, seed: int | None = None, n_envs: int | None = None, training: bool = True, normalize: bool = True
    ) -> VecEnv:
        """
        The VecEnv of this entry: wrappers, frame stacking and ``VecNormalize`` as configured, on the
        entry's ``vec_env`` backend (``"dummy"``, ``"subproc"`` or ``"envpool"``).

        :param seed: seed of the first env
        :param n_envs: number of envs (default: the entry's)
        :param training: False for an evaluation env (``VecNormalize`` frozen, rewards not normalised)
        :param normalize: False to leave out ``VecNormalize`` (to load saved statistics instead)
        """
        env: VecEnv = make_vec_env(
            self.env_id,
            n_envs=n_envs or self.n_envs,
            seed=seed,
            vec_env=self.vec_env,
            env_kwargs=self.env_kwargs,
            wrapper_class=self._wrapper(),
            num_threads=self.num_threads,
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

    def make_model(self, env: VecEnv | None = None, **kwargs: Any) -> BaseAlgorithm:
        """Construct the model; ``kwargs`` (seed, device, ...) override the entry."""
        return self.algo_class(
            self.policy, env if env is not None else self.make_env(kwargs.get("seed")), **{**self.hyperparams, **kwargs}
        )


def read_config(path: str | Path) -> dict[str, Any]:
    """A zoo-format YAML file as a mapping of env ids to entries, or a ConfigError saying what is wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {error}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(path)!r} must map env ids to hyperparameters")
    return data


def load_entry(
    algo: str,
    env_id: str,
    config: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> ZooEntry:
    """
    Read and check the entry of ``env_id`` for ``algo``.

    :param algo: algorithm name (a key of ``ALGOS``)
    :param env_id: Gymnasium env id, the entry's key
    :param config: a YAML file in zoo format (default: the packaged file of ``algo``)
    :param overrides: keys that replace or add to the entry (``-p key=value`` on the command line)
    :return: the checked entry
    :raises ConfigError: no entry for ``env_id`` (the error lists the entries), an unknown
        hyperparameter, a string where a number belongs, a malformed ``policy_kwargs``...
    """
    cls = check_algo(algo)
    path = Path(config) if config is not None else config_path(algo)
    data = read_config(path)
    if env_id not in data:
        raise ConfigError(f"no entry for {env_id!r} in {str(path)!r}: available entries are {', '.join(map(str, data))}")
    raw = dict(data[env_id] or {})
    raw.update(overrides or {})
    where = f"{algo} entry {env_id!r} of {str(path)!r}"

    entry = dict(raw)
    n_timesteps = entry.pop("n_timesteps", None)
    if n_timesteps is None:
        raise ConfigError(f"{where}: n_timesteps is missing")
    try:
        n_timesteps = int(float(n_timesteps))
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: n_timesteps={n_timesteps!r} is not a number") from None
    n_envs = entry.pop("n_envs", 1)
    if not isinstance(n_envs, int) or n_envs < 1:
        raise ConfigError(f"{where}: n_envs={n_envs!r} is invalid: expected an integer >= 1")
    policy = entry.pop("policy", "MlpPolicy")
    normalize_value = entry.pop("normalize", False)
    normalize: dict[str, Any] | None
    if normalize_value is True:
        normalize = {}
    elif normalize_value is False or normalize_value is None:
        normalize = None
    else:
        normalize = parse_kwargs(normalize_value, "normalize")
    frame_stack = entry.pop("frame_stack", None)
    env_kwargs = entry.pop("env_kwargs", None) or {}
    if not isinstance(env_kwargs, dict):
        raise ConfigError(f"{where}: env_kwargs={env_kwargs!r} is malformed: expected a mapping")
    env_wrapper = _class_specs(entry.pop("env_wrapper", None), "env_wrapper")
    callback = _class_specs(entry.pop("callback", None), "callback")

    parameters = constructor_parameters(cls)
    hyperparams: dict[str, Any] = {}
    for key, value in entry.items():
        if key not in parameters:
            close = difflib.get_close_matches(key, parameters, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"{where}: unknown hyperparameter {key!r} for {cls.__name__}{hint}")
        if key == "policy_kwargs":
            hyperparams[key] = parse_kwargs(value)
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
