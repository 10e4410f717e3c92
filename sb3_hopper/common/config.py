"""Zoo-format YAML configs, the algorithm-agnostic part: read a file, parse and check values (no code executed).

The files in ``zoo_configs/`` follow rl_zoo3's format: one file per algorithm, one entry per env id.
Nothing in a config file is executed: ``policy_kwargs`` and ``normalize`` strings such as
``dict(net_arch=[64, 64], activation_fn=nn.Tanh)`` go through a restricted parser that accepts
literals, ``dict(...)`` and a list of known torch classes. ``env_wrapper`` and ``callback`` name
classes by their import path (``module.Class``), as in rl_zoo3: a class is imported only from a trusted
package (``TRUSTED_PACKAGES``, plus what the user names) and only if it is of the key's kind
(``CLASS_KINDS``), checked before anything is built.
Reading an entry of a named algorithm is :func:`sb3_hopper.configs.load_entry` (it knows the algorithms);
``load_entry``, ``ZooEntry``, ``config_path`` and ``config_dir`` are still reachable from here, with a
DeprecationWarning.
"""

import ast
import importlib
import inspect
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from torch import nn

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

# The packages whose classes a config may name by import path (env_wrapper, callback) unless the user trusts more
TRUSTED_PACKAGES = ("stable_baselines3", "sb3_contrib", "rl_zoo3", "gymnasium", "sb3_hopper")
# The kind of class each import-path key accepts
CLASS_KINDS: dict[str, type] = {"env_wrapper": gym.Wrapper, "callback": BaseCallback}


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


def _import_class(path: Any, key: str, trusted: Sequence[str]) -> type:
    """The class at ``path``, imported only from a trusted package and only if it is of the kind ``key`` accepts."""
    kind = CLASS_KINDS[key]
    module_name, _, class_name = path.rpartition(".") if isinstance(path, str) else ("", "", "")
    if not module_name or not class_name:
        raise ConfigError(f"{key}: {path!r} is not an import path such as 'module.Class'")
    package = module_name.split(".")[0]
    if package not in trusted:
        raise ConfigError(
            f"{key}: {path!r} is not from a trusted package: accepted are {', '.join(trusted)} "
            f"(to trust another, name it: --trust {package} on the command line, trusted=[{package!r}] in load_entry)"
        )
    try:
        found = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"{key}: cannot import {path!r} ({error})") from None
    if not (isinstance(found, type) and issubclass(found, kind)):
        raise ConfigError(f"{key}: {path!r} is not a {kind.__module__}.{kind.__qualname__} subclass: accepted are those only")
    return found


def _class_specs(value: Any, key: str, trusted: Sequence[str] = TRUSTED_PACKAGES) -> list[tuple[type, dict[str, Any]]]:
    """
    rl_zoo3's wrapper/callback syntax: a path, a {path: kwargs} mapping, or a list of them. Every class is checked
    (a trusted package, the key's kind: ``CLASS_KINDS``) before any is built: a config file is data.
    """
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    specs: list[tuple[type, dict[str, Any]]] = []
    for item in items:
        if isinstance(item, str):
            specs.append((_import_class(item, key, trusted), {}))
        elif isinstance(item, dict) and len(item) == 1:
            ((path, kwargs),) = item.items()
            if kwargs is not None and not isinstance(kwargs, dict):
                raise ConfigError(f"{key}: the arguments of {path!r} are {kwargs!r}: expected a mapping of keywords")
            specs.append((_import_class(path, key, trusted), dict(kwargs or {})))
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


# Names that moved up to sb3_hopper.configs (they know the algorithms): reachable here as before
_MOVED = ("load_entry", "ZooEntry", "config_path", "config_dir", "check_algo")


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        warnings.warn(f"sb3_hopper.common.config.{name} moved to sb3_hopper.configs.{name}", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module("sb3_hopper.configs"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
