"""Zoo-format YAML configs, the algorithm-agnostic part: read a file, parse and check values (no code executed).

The files in ``zoo_configs/`` follow rl_zoo3's format: one file per algorithm, one entry per env id.
Nothing in a config file is executed: ``policy_kwargs`` and ``normalize`` strings such as
``dict(net_arch=[64, 64], activation_fn=nn.Tanh)`` go through a restricted parser that accepts
literals, ``dict(...)`` and a list of known torch classes. ``env_wrapper`` and ``callback`` name
classes by their import path (``module.Class``), as in rl_zoo3: a module is imported only when it lies under a
trusted module (``TRUSTED_MODULES``: the wrapper and callback modules of gymnasium, SB3, sb3_contrib, rl_zoo3 and
ours) or a package the user names (``--trust``), and a class only if it is of the key's kind (``CLASS_KINDS``),
checked before anything is built.
Reading an entry of a named algorithm is :func:`sb3_hopper.configs.load_entry` (it knows the algorithms).
"""

import ast
import importlib
import inspect
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize
from torch import nn

from sb3_hopper.common.checks import check_auto_coefficient, cut, parse_number, shown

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

# The modules whose classes a config may name by import path (env_wrapper, callback; with `sb3-hopper zoo` also
# vec_env_wrapper) unless the user trusts a package: a name matches a module and those under it, whole components
# ("gymnasium.wrappers" covers gymnasium.wrappers.common, not gymnasium.wrappersx). Modules of wrappers and callbacks
# only, not whole packages: importing a module runs its top-level code, and a trusted package holds scripts
# (rl_zoo3.benchmark parses the command line and benchmarks when imported). A dotted `policy` (which rl_zoo3 imports;
# none of its own configs names one) is under none of them: it needs --trust.
TRUSTED_MODULES = (
    "gymnasium.wrappers",
    "stable_baselines3.common.atari_wrappers",
    "stable_baselines3.common.callbacks",
    "stable_baselines3.common.monitor",
    "stable_baselines3.common.vec_env",
    "sb3_contrib.common.wrappers",
    "sb3_contrib.common.maskable.callbacks",
    "rl_zoo3.callbacks",
    "rl_zoo3.wrappers",
    "sb3_hopper.callbacks",
)
# The earlier name, for code that imported it: what a config may name without --trust is TRUSTED_MODULES
TRUSTED_PACKAGES = TRUSTED_MODULES
# The kind of class each import-path key accepts (vec_env_wrapper and a dotted policy: rl_zoo3's keys, checked by
# `sb3-hopper zoo`)
CLASS_KINDS: dict[str, type] = {
    "env_wrapper": gym.Wrapper,
    "callback": BaseCallback,
    "vec_env_wrapper": VecEnvWrapper,
    "policy": BasePolicy,
}
# Keys whose string value may be 'auto' or 'auto_<initial value>' when the class's default is 'auto' (SAC's)
AUTO_KEYS = ("ent_coef",)
# The largest config file read: the packaged ones are a few kB, and PyYAML reads about a megabyte a second
MAX_CONFIG_BYTES = 1 << 20
# The most values one key's value may hold once YAML's aliases are expanded (as printing or copying it expands them:
# gymnasium's errors print env_kwargs, rl_zoo3 prints the entry): a "billion laughs" file is a few lines
MAX_VALUE_ITEMS = 100_000


class ConfigError(ValueError):
    """A config entry that cannot be used: raised before any environment or model is built."""


class LinearSchedule:
    """
    ``lin_<value>``: the value times the progress remaining (from 1 to 0), as rl_zoo3's linear schedule, and 0 below
    it. The last rollout of an on-policy ``learn`` goes past ``total_timesteps`` where they are not a multiple of the
    rollout (1M steps in rollouts of 8 x 32: 1,000,192 steps), and SB3 then gives the last update a progress remaining
    below 0 (-0.000192): rl_zoo3's schedule makes that a negative learning rate, a step up the loss.
    """

    def __init__(self, initial_value: float):
        self.initial_value = initial_value

    def __call__(self, progress_remaining: float) -> float:
        return max(progress_remaining, 0.0) * self.initial_value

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
        f"{shown(ast.unparse(node))} is not allowed in {shown(text)}: accepted are numbers, strings, lists, dict(...) "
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
                    raise ConfigError(f"{key}: {class_key}={shown(parsed[class_key])} is not an accepted class")
                parsed[class_key] = _ALLOWED_NAMES[parsed[class_key]]
    elif isinstance(text, str):
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except (SyntaxError, MemoryError, RecursionError) as error:  # the last two: nesting too deep for the parser
            raise ConfigError(f"{key}={shown(text)} is malformed: {getattr(error, 'msg', type(error).__name__)}") from None
        try:
            parsed = _literal(tree.body, text)
        except ConfigError as error:
            raise ConfigError(f"{key}: {error}") from None
        if not isinstance(parsed, dict):
            raise ConfigError(f"{key}={shown(text)} is malformed: expected dict(...) or {{...}}")
        for class_key in _CLASS_KEYS:  # a quoted class in Python text is a string: it would fail when called
            if isinstance(parsed.get(class_key), str):
                raise ConfigError(f"{key}: {class_key}={shown(parsed[class_key])} is a string: write the class unquoted")
    else:
        raise ConfigError(
            f"{key}={shown(text)} is malformed: expected a mapping or a string such as 'dict(net_arch=[64, 64])'"
        )
    # Keyword arguments: a key 1 or null (YAML's) would fail later in a constructor, far from the config
    for name in parsed:
        if not (isinstance(name, str) and name.isidentifier()):
            raise ConfigError(f"{key}: the key {shown(name)} is not a keyword name: expected an identifier such as net_arch")
    return parsed


def _dotted(name: Any) -> bool:
    return isinstance(name, str) and all(part.isidentifier() for part in name.split("."))


def check_trusted(trusted: Sequence[str]) -> tuple[str, ...]:
    """
    The packages (or modules) a user trusts, as ``--trust`` and ``trusted=`` name them, checked to be module paths.

    :param trusted: module paths such as ``my_package`` or ``my_package.wrappers``
    :return: them, as a tuple
    :raises ConfigError: a name that is not a module path (``''``, ``'a b'``, ``'../x'``)
    """
    if isinstance(trusted, str):  # a string is a sequence of one-letter "packages"
        trusted = [trusted]
    for name in trusted:
        if not _dotted(name):
            raise ConfigError(f"--trust {shown(name)} is not a package name: expected a module path such as my_package")
    return tuple(trusted)


def _under(module: str, prefix: str) -> bool:
    """Whether ``module`` is ``prefix`` or inside it, comparing whole path components."""
    return module == prefix or module.startswith(f"{prefix}.")


def _import_class(path: Any, key: str, trusted: Sequence[str]) -> type:
    """
    The class at ``path``, imported only when its module lies under ``TRUSTED_MODULES`` or a package of ``trusted``,
    and only if it is of the kind ``key`` accepts. Nothing is imported before the path is accepted: importing a module
    runs its code.
    """
    kind = CLASS_KINDS[key]
    module_name, _, class_name = path.rpartition(".") if _dotted(path) else ("", "", "")
    if not module_name or not class_name:
        raise ConfigError(f"{key}: {shown(path)} is not an import path such as 'module.Class'")
    if not any(_under(module_name, prefix) for prefix in (*TRUSTED_MODULES, *trusted)):
        package = module_name.split(".")[0]
        raise ConfigError(
            f"{key}: {shown(path)} is not from a trusted package or module: accepted are the classes of "
            f"{', '.join(TRUSTED_MODULES + tuple(trusted))} (to trust a package, name it: --trust {package} on the "
            f"command line of train, evaluate or zoo, trusted=[{package!r}] in load_entry)"
        )
    try:
        found = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as error:
        raise ConfigError(f"{key}: cannot import {shown(path)} ({cut(str(error))})") from None
    if not (isinstance(found, type) and issubclass(found, kind)):
        raise ConfigError(
            f"{key}: {shown(path)} is not a {kind.__module__}.{kind.__qualname__} subclass: accepted are those only"
        )
    if inspect.isabstract(found):  # BaseCallback itself: it would fail only when built, after the run folder is made
        raise ConfigError(f"{key}: {shown(path)} is abstract: accepted are classes that can be built, such as its subclasses")
    return found


def _class_specs(value: Any, key: str, trusted: Sequence[str] = ()) -> list[tuple[type, dict[str, Any]]]:
    """
    rl_zoo3's wrapper/callback syntax: a path, a {path: kwargs} mapping, or a list of them. Every class is checked
    (a trusted module or package, the key's kind: ``CLASS_KINDS``) before any is built: a config file is data.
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
                raise ConfigError(f"{key}: the arguments of {shown(path)} are {shown(kwargs)}: expected a mapping of keywords")
            specs.append((_import_class(path, key, trusted), dict(kwargs or {})))
        else:
            raise ConfigError(f"{key}={shown(item)} is malformed: expected 'module.Class' or {{'module.Class': {{kwargs}}}}")
    return specs


def constructor_parameters(cls: type) -> dict[str, inspect.Parameter]:
    """
    The keyword arguments ``cls`` accepts, following ``**kwargs`` up the class hierarchy, except where a class's
    ``**kwargs`` only refuses arguments (its ``refused_arguments``: sb3-hopper's on-policy classes).
    """
    parameters: dict[str, inspect.Parameter] = {}
    for klass in cls.__mro__:
        if "__init__" not in vars(klass):
            continue
        signature = inspect.signature(klass.__init__)  # type: ignore[misc]
        for name, parameter in signature.parameters.items():
            variadic = parameter.kind in (inspect.Parameter.VAR_KEYWORD, inspect.Parameter.VAR_POSITIONAL)
            if name not in ("self", "policy", "env") and not variadic:
                parameters.setdefault(name, parameter)
        refuses = "refused_arguments" in vars(klass) or hasattr(klass, "refuse_arguments")
        if refuses or not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in signature.parameters.values()):
            break
    return parameters


def parse_schedule(key: str, value: str, where: str) -> LinearSchedule:
    """
    The schedule a string ``lin_<initial value>`` writes, or a ConfigError naming ``key``.

    :param key: the config key, for the message
    :param value: its string value
    :param where: the entry, for the message
    """
    initial = parse_number(value[len("lin_") :]) if value.startswith("lin_") else None
    if initial is None:
        reason = f": {shown(value[len('lin_') :])} is not a finite number" if value.startswith("lin_") else ""
        raise ConfigError(f"{where}: {key}={shown(value)} is a string where a number or a schedule 'lin_<value>' "
                          f"belongs{reason}")  # fmt: skip
    return LinearSchedule(initial)


def _check_value(key: str, value: Any, default: Any, where: str) -> Any:
    numeric = key in SCHEDULE_KEYS or (isinstance(default, (int, float)) and not isinstance(default, bool))
    if numeric and isinstance(value, str):
        try:
            float(value)
        except ValueError:
            pass
        else:
            raise ConfigError(
                f"{where}: {key}={shown(value)} is a string where a number belongs: write !!float {shown(value)[1:-1]}"
            )
        if key in SCHEDULE_KEYS:
            return parse_schedule(key, value, where)
        raise ConfigError(f"{where}: {key}={shown(value)} is a string where a number belongs")
    if key in AUTO_KEYS and isinstance(default, str) and isinstance(value, str):
        # SAC's 'auto' / 'auto_0.1': SB3 would read a bad initial value with an unnamed float() when setting up
        try:
            check_auto_coefficient(key, value)
        except ValueError as error:
            raise ConfigError(f"{where}: {error}") from None
    if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float) and value.is_integer():
        return int(value)  # buffer_size: !!float 1e6
    return value


def _expanded_size(value: Any, sizes: dict[int, int]) -> int:
    """How many values ``value`` holds with its shared parts counted each time (counting stops past the limit)."""
    if not isinstance(value, (list, tuple, dict)):
        return 1
    if id(value) not in sizes:
        sizes[id(value)] = MAX_VALUE_ITEMS + 1  # a value inside itself (YAML can write one) counts as too large
        total = 1
        for item in (item for pair in value.items() for item in pair) if isinstance(value, dict) else value:
            total += _expanded_size(item, sizes)
            if total > MAX_VALUE_ITEMS:
                break
        sizes[id(value)] = total
    return sizes[id(value)]


def check_size(key: Any, value: Any, where: str) -> None:
    """
    Refuse a value of more than ``MAX_VALUE_ITEMS`` values once YAML's aliases are expanded: a few lines of YAML can
    repeat a list a billion times (each alias is the same object), which costs nothing to read and hours to print.

    :param key: the config key, for the message
    :param value: its value
    :param where: the entry, for the message
    """
    try:
        size = _expanded_size(value, {})
    except RecursionError:  # nested deeper than Python's stack
        size = MAX_VALUE_ITEMS + 1
    if size > MAX_VALUE_ITEMS:
        raise ConfigError(
            f"{where}: {shown(key)} holds more than {MAX_VALUE_ITEMS} values once its YAML aliases are expanded: "
            f"accepted are values of up to {MAX_VALUE_ITEMS} ({shown(value)})"
        )


def check_budget(value: Any, where: str) -> int:
    """
    ``n_timesteps`` as a number of timesteps: a whole number >= 1 (``!!float 1e6`` and the string ``'1e6'`` too).

    :param value: the entry's value
    :param where: the entry, for the message
    :return: the budget
    :raises ConfigError: a missing budget, not a number, zero or negative, fractional, infinite or NaN
    """
    if value is None:
        raise ConfigError(f"{where}: n_timesteps is missing")
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ConfigError(f"{where}: n_timesteps={shown(value)} is not a number")
    try:
        number = float(value)
    except ValueError:
        raise ConfigError(f"{where}: n_timesteps={shown(value)} is not a number") from None
    except OverflowError:  # an integer of more than 308 digits
        number = math.inf
    if not (math.isfinite(number) and number >= 1 and number.is_integer()):
        raise ConfigError(f"{where}: n_timesteps={shown(value)} is invalid: expected a whole number of timesteps >= 1")
    return int(number)


# VecNormalize's keyword arguments that a config's normalize may give (training: the run's, set when the env is built)
_NORMALIZE_FLAGS = ("norm_obs", "norm_reward")
_NORMALIZE_POSITIVE = ("clip_obs", "clip_reward", "epsilon")


def check_normalize(kwargs: dict[str, Any], where: str) -> dict[str, Any]:
    """
    ``normalize``'s keyword arguments, checked as ``VecNormalize`` means them: known keys, ``norm_obs`` and
    ``norm_reward`` booleans, ``clip_obs``, ``clip_reward`` and ``epsilon`` positive (the clips may be ``.inf``: no
    clipping), ``gamma`` in (0, 1], ``norm_obs_keys`` a list of strings or null.

    :param kwargs: the parsed ``normalize`` value
    :param where: the entry, for the message
    :return: ``kwargs``
    """
    accepted = [
        name for name in inspect.signature(VecNormalize.__init__).parameters if name not in ("self", "venv", "training")
    ]
    for key, value in kwargs.items():
        numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
        if key not in accepted:
            raise ConfigError(f"{where}: normalize has an unknown key {shown(key)}: accepted are {', '.join(accepted)}")
        if key in _NORMALIZE_FLAGS and not isinstance(value, bool):
            raise ConfigError(f"{where}: normalize {key}={shown(value)} is invalid: expected true or false")
        if key in _NORMALIZE_POSITIVE and not (numeric and value > 0 and (key != "epsilon" or math.isfinite(value))):
            finite = "a finite number" if key == "epsilon" else "a number (.inf: no clipping)"
            raise ConfigError(f"{where}: normalize {key}={shown(value)} is invalid: expected {finite} > 0")
        if key == "gamma" and not (numeric and 0 < value <= 1):
            raise ConfigError(f"{where}: normalize gamma={shown(value)} is out of range: accepted values are in (0, 1]")
        if key == "norm_obs_keys" and not (
            value is None or (isinstance(value, list) and all(isinstance(k, str) for k in value))
        ):
            raise ConfigError(f"{where}: normalize norm_obs_keys={shown(value)} is invalid: expected a list of keys or null")
    return kwargs


def read_yaml(path: str | Path, name: str | None = None) -> Any:
    """
    A YAML file read within bounds: a regular file of at most ``MAX_CONFIG_BYTES`` (a FIFO or a device is never
    opened), in UTF-8, through PyYAML's safe loader (no Python tags), nested within Python's stack; a ConfigError
    saying what is wrong with it otherwise. The reader of ``--config`` files (:func:`read_config`) and of a run's
    ``config.yml`` (:func:`read_run_config`).

    :param path: the file
    :param name: how the messages name it (default: ``config file 'PATH'``)
    """
    path = Path(path)
    name = name or f"config file {shown(str(path))}"
    try:
        size, exists = (path.stat().st_size if path.is_file() else None), path.exists()
    except (OSError, ValueError):  # a name too long, a NUL in it
        size, exists = None, False
    if size is None:
        raise ConfigError(f"{name} {'is not a regular file' if exists else 'does not exist'}")
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{name} has {size} bytes: accepted are config files of up to {MAX_CONFIG_BYTES}")
    try:
        return yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        problem = " ".join(str(error).split())  # PyYAML's message spans lines: one line, bounded
        raise ConfigError(f"{name} is not valid YAML: {cut(problem)}") from None
    except (ValueError, RecursionError) as error:  # an integer of more than 4300 digits; nesting deeper than Python's stack
        raise ConfigError(f"{name} is not valid YAML: {type(error).__name__}: {cut(str(error))}") from None
    except OSError as error:  # removed or made unreadable since the stat
        raise ConfigError(f"{name} is unreadable ({type(error).__name__}: {cut(str(error))})") from None


def read_config(path: str | Path) -> dict[str, Any]:
    """A zoo-format YAML file as a mapping of env ids to entries, or a ConfigError saying what is wrong with it."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"config file {shown(str(path))} must map env ids to hyperparameters")
    return data


def read_run_config(path: str | Path, name: str | None = None) -> dict[str, Any]:
    """
    A run's ``config.yml`` (which :func:`sb3_hopper.run.run` writes) read as a ``--config`` file is (:func:`read_yaml`),
    and each of its values bounded once YAML's aliases are expanded (:func:`check_size`): a file of a few lines can
    hold a value of a billion items, which costs nothing to read and the machine's memory to compare or print.

    :param path: the file
    :param name: how the messages name it (default: ``'PATH'``)
    :return: its mapping (its keys as they are: the caller checks those it reads)
    :raises ConfigError: it is not a mapping, or one of the reasons of :func:`read_yaml` or :func:`check_size`
    """
    name = name or shown(str(path))
    data = read_yaml(path, name)
    if not isinstance(data, dict):
        raise ConfigError(f"{name} is not a run's record ({type(data).__name__}, not a mapping)")
    for key, value in data.items():
        check_size(key, value, name)
    return data
