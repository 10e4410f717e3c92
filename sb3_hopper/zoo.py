"""rl_zoo3 integration (the ``zoo`` extra): our algorithms and configs inside rl_zoo3's own loop.

rl_zoo3 has no plugin hook: ``register()`` adds our algorithms to its ``ALGOS`` dict, our samplers
to its hyperparameter-optimisation tables, and ``critic_learning_rate`` to the keys whose
``lin_<value>`` strings it turns into schedules. ``run_zoo("train", argv)`` then runs
``rl_zoo3.train`` with ``--conf-file`` pointing at our packaged config of ``--algo`` unless one is
given; every other flag passes through (``-n``, ``--seed``, ``-optimize``, ``--eval-freq``...).

    sb3-hopper zoo train --algo reinforce --env Hopper-v4 -n 100000 --seed 0
    sb3-hopper zoo enjoy --algo reinforce --env Hopper-v4 --folder logs --no-render -n 5000

rl_zoo3 evaluates some config strings as Python (``policy_kwargs``, ``normalize``...) and imports the classes a
config names: before rl_zoo3 reads a config file given with ``--conf-file`` (or our packaged one),
:func:`check_zoo_config` checks it with our parser (:mod:`sb3_hopper.common.config`), and ``zoo enjoy`` checks
the files of the run folder it reads (:func:`check_zoo_run`). ``--trust PACKAGE ...`` among the arguments is ours
(as ``train --trust``), taken out before rl_zoo3 sees them. rl_zoo3's own command-line values (``-params``,
``--env-kwargs``, ``--gym-packages``) are the user's own code and are not checked, nor are the model files
(``-i``, a run's ``.zip`` and ``vecnormalize.pkl``), which SB3 unpickles.
"""

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml
from torch import nn

from sb3_hopper import registry
from sb3_hopper.common.checks import check_auto_coefficient, cut, shown
from sb3_hopper.common.config import (
    _ALLOWED_NAMES,
    AUTO_KEYS,
    SCHEDULE_KEYS,
    ConfigError,
    _class_specs,
    _import_class,
    check_budget,
    check_normalize,
    check_size,
    check_trusted,
    parse_kwargs,
    parse_schedule,
    read_config,
)
from sb3_hopper.common.extras import install_command, require
from sb3_hopper.configs import config_path, load_entry
from sb3_hopper.registry import SAC

INSTALL_HINT = f"sb3-hopper zoo needs rl_zoo3: {install_command('zoo')}"

_NET_ARCH = {"small": [64, 64], "medium": [256, 256]}
_ACTIVATION = {"tanh": nn.Tanh, "relu": nn.ReLU}

# What rl_zoo3 does with a config entry's values (rl_zoo3/exp_manager.py, utils.py): the strings it evaluates as Python
# (replay_buffer_class too: a name, looked up in exp_manager), the keys whose classes it imports, its schedule keys
# (any '<name>_<value>' string, read with an unnamed float()) and ours
ZOO_EVAL_KEYS = ("policy_kwargs", "replay_buffer_kwargs", "monitor_kwargs", "normalize")
ZOO_IMPORT_KEYS = ("env_wrapper", "vec_env_wrapper", "callback")
ZOO_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf", "delta_std", *SCHEDULE_KEYS)
# The packages trusted by the running `sb3-hopper zoo` (its --trust), for the checks inside rl_zoo3's loop
_trusted: tuple[str, ...] = ()


def convert_pg_params(sampled: dict[str, Any]) -> dict[str, Any]:
    """Optuna's sampled values -> constructor arguments of our on-policy algorithms."""
    copied = ("learning_rate", "critic_learning_rate", "n_critic_updates", "normalize_advantage")
    hyperparams: dict[str, Any] = {key: sampled[key] for key in copied if key in sampled}
    if "one_minus_gamma" in sampled:
        hyperparams["gamma"] = 1 - sampled["one_minus_gamma"]
    if "one_minus_gae_lambda" in sampled:
        hyperparams["gae_lambda"] = 1 - sampled["one_minus_gae_lambda"]
    hyperparams["policy_kwargs"] = dict(
        net_arch=_NET_ARCH[sampled.get("net_arch", "small")], activation_fn=_ACTIVATION[sampled.get("activation_fn", "tanh")]
    )
    return hyperparams


def _pg_sampler(critic_updates: list[int], gae: bool) -> Callable[..., dict[str, Any]]:
    def sample(trial: Any, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        """Optuna sampler over the actor's and the critic's learning rates, the critic's iterations, gamma (and lambda)."""
        sampled = {
            "learning_rate": trial.suggest_float("learning_rate", 1e-5, 3e-3, log=True),
            "critic_learning_rate": trial.suggest_float("critic_learning_rate", 1e-4, 1e-2, log=True),
            "n_critic_updates": trial.suggest_categorical("n_critic_updates", critic_updates),
            "one_minus_gamma": trial.suggest_float("one_minus_gamma", 1e-4, 0.05, log=True),
            "normalize_advantage": trial.suggest_categorical("normalize_advantage", [False, True]),
            "net_arch": trial.suggest_categorical("net_arch", list(_NET_ARCH)),
            "activation_fn": trial.suggest_categorical("activation_fn", list(_ACTIVATION)),
        }
        if gae:
            sampled["one_minus_gae_lambda"] = trial.suggest_float("one_minus_gae_lambda", 1e-3, 0.2, log=True)
        return convert_pg_params(sampled)

    return sample


def register() -> None:
    """Make rl_zoo3 aware of our algorithms, samplers and schedule keys (idempotent)."""
    from rl_zoo3 import exp_manager, hyperparams_opt, utils

    names = registry.CONFIG_NAMES
    utils.ALGOS.update({name: registry.REGISTRY[name].algo_class for name in names})
    # A record's sampler by its key (sb3_hopper.registry.Algo.sampler)
    samplers = {
        "reinforce": _pg_sampler([5, 10, 20, 40, 80], gae=False),
        "gae_reinforce": _pg_sampler([5, 10, 20, 40, 80], gae=True),
        "one_step_ac": _pg_sampler([1, 2, 5, 10], gae=False),
        "one_step_ac_online": _pg_sampler([1, 2, 5], gae=False),
        "sac": hyperparams_opt.sample_sac_params,
    }
    for name in names:
        record = registry.REGISTRY[name]
        if record.sampler is None:
            continue
        hyperparams_opt.HYPERPARAMS_SAMPLER[name] = samplers[record.sampler]
        converter = hyperparams_opt.convert_offpolicy_params if record.family == SAC else convert_pg_params
        hyperparams_opt.HYPERPARAMS_CONVERTER[name] = converter  # type: ignore[assignment]

    manager = exp_manager.ExperimentManager
    if not getattr(manager._preprocess_schedules, "_sb3_hopper", False):
        original = manager._preprocess_schedules

        def _preprocess_schedules(hyperparams: dict[str, Any]) -> dict[str, Any]:
            # Before rl_zoo3's unnamed float(): the config's values and -params' alike
            _check_strings(hyperparams, "the hyperparameters")
            hyperparams = original(hyperparams)
            for key in SCHEDULE_KEYS:
                value = hyperparams.get(key)
                if isinstance(value, str):
                    hyperparams[key] = parse_schedule(key, value, "the hyperparameters")
            return hyperparams

        _preprocess_schedules._sb3_hopper = True  # type: ignore[attr-defined]
        manager._preprocess_schedules = staticmethod(_preprocess_schedules)  # type: ignore[method-assign,assignment]
    if not getattr(manager.read_hyperparameters, "_sb3_hopper", False):
        read = manager.read_hyperparameters

        def read_hyperparameters(self: Any) -> tuple[dict[str, Any], dict[str, Any]]:
            # The file rl_zoo3 itself is about to read, whatever spelling of --conf-file run_zoo's own check met
            if not _is_rl_zoo3s_own(self.config):
                check_zoo_config(self.config, self.algo, self.env_name.gym_id, _trusted)
            return read(self)

        read_hyperparameters._sb3_hopper = True  # type: ignore[attr-defined]
        manager.read_hyperparameters = read_hyperparameters  # type: ignore[method-assign]


def _guard_enjoy() -> None:
    """Make rl_zoo3's enjoy check a run's files (:func:`check_zoo_run`) before it reads them (idempotent)."""
    from rl_zoo3 import enjoy  # here, not in register(): a third of a second that train does not need

    if getattr(enjoy.get_saved_hyperparams, "_sb3_hopper", False):
        return
    saved = enjoy.get_saved_hyperparams

    def get_saved_hyperparams(stats_path: str, *args: Any, **kwargs: Any) -> Any:
        # enjoy reads the run's config.yml and args.yml with PyYAML's unsafe loader, then evals normalize: the folder
        # is the one enjoy found (--folder, --exp-id), so the check reads what it reads
        check_zoo_run(stats_path, _trusted)
        return saved(stats_path, *args, **kwargs)

    get_saved_hyperparams._sb3_hopper = True  # type: ignore[attr-defined]
    enjoy.get_saved_hyperparams = get_saved_hyperparams


def _is_rl_zoo3s_own(path: str) -> bool:
    """Whether ``path`` is one of rl_zoo3's packaged configs (its default for its algorithms): rl_zoo3's own code."""
    from rl_zoo3 import exp_manager

    own = Path(exp_manager.__file__).resolve().parent / "hyperparams"
    return Path(path).resolve().parent == own


def _check_strings(hyperparams: dict[str, Any], where: str) -> None:
    """The strings of an entry that rl_zoo3 reads with float(): schedules and SAC's 'auto_<value>', named."""
    for key, value in hyperparams.items():
        if key in ZOO_SCHEDULE_KEYS and isinstance(value, str):
            parse_schedule(key, value, where)
        if key in AUTO_KEYS and isinstance(value, str):
            try:
                check_auto_coefficient(key, value)
            except ValueError as error:
                raise ConfigError(f"{where}: {error}") from None


def check_zoo_entry(hyperparams: Any, where: str, trusted: Sequence[str] = ()) -> None:
    """
    Refuse what rl_zoo3 would run or import from a config entry, and what our parser refuses there: a string it
    evaluates (``policy_kwargs``, ``replay_buffer_kwargs``, ``monitor_kwargs``, ``normalize``) that is more than
    literals, ``dict(...)`` and the torch classes of :func:`~sb3_hopper.common.config.parse_kwargs`; a
    ``replay_buffer_class`` that is not a buffer class of rl_zoo3's namespace; a class it imports (``env_wrapper``,
    ``vec_env_wrapper``, ``callback``, a dotted ``policy``) outside the trusted modules and ``trusted``; a schedule,
    an ``'auto_<value>'``, a budget or ``normalize`` arguments without a meaning.

    :param hyperparams: the entry (a mapping of keys to values)
    :param where: the entry, for the message
    :param trusted: packages the user trusts (``--trust``)
    :raises ConfigError: one sentence naming the key
    """
    from rl_zoo3 import exp_manager
    from stable_baselines3.common.buffers import BaseBuffer

    if not isinstance(hyperparams, dict):
        raise ConfigError(f"{where} is {shown(hyperparams)}: expected a mapping of hyperparameters")
    for key, value in hyperparams.items():
        if not isinstance(key, str):
            raise ConfigError(f"{where}: the key {shown(key)} is not a name: expected a hyperparameter such as gamma")
        check_size(key, value, where)  # rl_zoo3 prints every entry it reads
        try:
            if key in ZOO_EVAL_KEYS and isinstance(value, str):
                value = parse_kwargs(value, key)
            if key == "normalize" and isinstance(value, dict):
                check_normalize(value, where)
            if key == "replay_buffer_class" and isinstance(value, str):
                found = getattr(exp_manager, value, None) if value.isidentifier() else None
                if not (isinstance(found, type) and issubclass(found, BaseBuffer)):
                    raise ConfigError(f"replay_buffer_class={shown(value)} is not a replay buffer class rl_zoo3 knows")
            if key in ZOO_IMPORT_KEYS:
                _class_specs(value, key, trusted)
            if key == "policy" and isinstance(value, str) and "." in value:
                _import_class(value, "policy", trusted)
        except ConfigError as error:
            raise ConfigError(f"{where}: {error}") from None
        if key == "n_timesteps":
            check_budget(value, where)
    _check_strings(hyperparams, where)


def check_zoo_config(path: str | Path, algo: str, env_id: str, trusted: Sequence[str] = ()) -> None:
    """
    Check a config file before rl_zoo3 reads it: a YAML file (rl_zoo3 runs a ``.py`` file and imports a module
    name), every entry through :func:`check_zoo_entry`, and for an algorithm of ours the entry rl_zoo3 will use (that
    of ``env_id``, else ``default``) through :func:`~sb3_hopper.configs.load_entry`.

    :param path: the ``--conf-file``
    :param algo: rl_zoo3's ``--algo``
    :param env_id: rl_zoo3's ``--env``
    :param trusted: packages the user trusts (``--trust``)
    :raises ConfigError: one sentence naming the file, the entry and the key
    """
    trusted = check_trusted(trusted)
    if not str(path).endswith((".yml", ".yaml")):  # rl_zoo3's own test, case and all
        raise ConfigError(
            f"--conf-file {shown(str(path))} is not a YAML file (.yml or .yaml): rl_zoo3 would run a Python file or "
            "import a module, and sb3-hopper zoo accepts data only"
        )
    data = read_config(path)
    if algo in registry.CONFIG_NAMES:
        load_entry(algo, env_id if env_id in data or "default" not in data else "default", path, trusted=trusted)
    for env_key, entry in data.items():
        check_zoo_entry(entry, f"{algo} entry {shown(env_key)} of {shown(str(path))}", trusted)


class _SavedLoader(yaml.SafeLoader):
    """
    YAML as rl_zoo3 writes a run's ``config.yml`` and ``args.yml`` (``yaml.dump`` of OrderedDicts): the safe loader,
    plus OrderedDicts of pairs, tuples and the torch classes ``policy_kwargs`` may name. Any other ``python/`` tag,
    which enjoy's unsafe loader would construct (``!!python/object/apply:os.system``), is an error.
    """


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> dict[Any, Any]:
    pairs = loader.construct_sequence(node, deep=True) if isinstance(node, yaml.SequenceNode) else None  # type: ignore[arg-type]
    if not (pairs and len(pairs) == 1 and all(isinstance(pair, list) and len(pair) == 2 for pair in pairs[0])):
        raise yaml.constructor.ConstructorError(None, None, "an OrderedDict of another form than yaml.dump's", node.start_mark)
    return {key: value for key, value in pairs[0]}


def _torch_class(loader: yaml.SafeLoader, suffix: str, node: yaml.Node) -> type:
    allowed = {f"{cls.__module__}.{cls.__qualname__}": cls for cls in _ALLOWED_NAMES.values()}
    if suffix not in allowed:
        raise yaml.constructor.ConstructorError(
            None, None, f"the name {shown(suffix)} is not an accepted class", node.start_mark
        )
    return allowed[suffix]


_SavedLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
_SavedLoader.add_constructor(
    "tag:yaml.org,2002:python/tuple",
    lambda loader, node: tuple(loader.construct_sequence(node, deep=True)),  # type: ignore[arg-type]
)
_SavedLoader.add_multi_constructor("tag:yaml.org,2002:python/name:", _torch_class)


def check_zoo_run(stats_path: str | Path, trusted: Sequence[str] = ()) -> None:
    """
    Check the files ``zoo enjoy`` reads from a run folder (``logs/ALGO/ENV_1/ENV``) before rl_zoo3 reads them:
    ``config.yml`` and ``args.yml``, which it loads with PyYAML's unsafe loader, as plain YAML (:class:`_SavedLoader`),
    and the saved hyperparameters through :func:`check_zoo_entry` (enjoy evals ``normalize`` and imports the
    wrappers). The model and ``vecnormalize.pkl`` beside them are SB3's pickles: not checked.

    :param stats_path: the folder of the run's ``config.yml``
    :param trusted: packages the user trusts (``--trust``)
    :raises ConfigError: one sentence naming the file
    """
    for name in ("config.yml", "args.yml"):
        path = Path(stats_path) / name
        if not path.is_file():
            continue
        try:
            data = yaml.load(path.read_text(), Loader=_SavedLoader)  # a safe loader: see _SavedLoader
        except (yaml.YAMLError, ValueError, TypeError, RecursionError) as error:
            problem = " ".join(str(error).split())
            raise ConfigError(
                f"{shown(str(path))} is not a file that rl_zoo3 writes, and enjoy would run it: {cut(problem)}"
            ) from None
        if name == "config.yml":
            check_zoo_entry(data, f"the saved hyperparameters {shown(str(path))}", trusted)


def _with_default_config(argv: list[str]) -> list[str]:
    if any(arg in ("--conf-file", "-conf", "--conf") or arg.startswith("--conf-file=") for arg in argv):
        return argv
    algo = next((argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--algo"), None)
    if algo in registry.CONFIG_NAMES:
        return [*argv, "--conf-file", str(config_path(algo))]
    return argv


def _split_trust(argv: Sequence[str]) -> tuple[list[str], tuple[str, ...]]:
    """rl_zoo3's arguments without ours, ``--trust PACKAGE ...`` (or ``--trust=PACKAGE``), and the packages named."""
    rest: list[str] = []
    trusted: list[str] = []
    index = 0
    while index < len(argv):
        arg = argv[index]
        index += 1
        if arg.startswith("--trust="):
            trusted.append(arg.partition("=")[2])
        elif arg == "--trust":
            start = index
            while index < len(argv) and not argv[index].startswith("-"):
                index += 1
            if index == start:
                raise ConfigError("--trust expects at least one PACKAGE")
            trusted += argv[start:index]
        else:
            rest.append(arg)
    return rest, check_trusted(trusted)


class _Refusal(Exception):
    """An argument error of our reading of rl_zoo3's arguments: rl_zoo3's own parser reports those."""


class _ZooArguments(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # type: ignore[override]
        raise _Refusal(message)


def _zoo_options(argv: Sequence[str]) -> argparse.Namespace | None:
    """The ``--algo``, ``--env`` and ``--conf-file`` rl_zoo3's train will read (its names and defaults), or None."""
    parser = _ZooArguments(add_help=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file", default=None)
    try:
        return parser.parse_known_args(list(argv))[0]
    except _Refusal:
        return None


def run_zoo(command: str, argv: Sequence[str]) -> int:
    """
    Run rl_zoo3's ``train`` or ``enjoy`` with our algorithms registered, after checking the config file it will read
    (:func:`check_zoo_config`; enjoy: the run's files, :func:`check_zoo_run`).

    :param command: ``"train"`` or ``"enjoy"``
    :param argv: rl_zoo3's arguments, and ours: ``--trust PACKAGE ...``
    :return: the exit status
    :raises ConfigError: a config file that rl_zoo3 would execute, or that our parser refuses
    """
    global _trusted
    try:
        require("rl_zoo3", "zoo", "sb3-hopper zoo")
    except ImportError as error:
        print(error, file=sys.stderr)
        return 2
    args, trusted = _split_trust(argv)
    register()
    if command == "train":
        args = _with_default_config(args)
        options = _zoo_options(args)
        # No --conf-file: rl_zoo3's packaged file of one of its own algorithms (ours get theirs from _with_default_config)
        if options is not None and options.conf_file is not None:
            check_zoo_config(options.conf_file, options.algo, options.env, trusted)
    saved_argv, saved_trusted = sys.argv, _trusted
    sys.argv, _trusted = [f"rl_zoo3 {command}", *args], trusted
    try:
        if command == "train":
            from rl_zoo3.train import train

            train()
        else:
            _guard_enjoy()
            from rl_zoo3.enjoy import enjoy

            enjoy()
    finally:
        sys.argv, _trusted = saved_argv, saved_trusted
    return 0
