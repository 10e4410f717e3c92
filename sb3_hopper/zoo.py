"""rl_zoo3 integration (the ``zoo`` extra): our algorithms and configs inside rl_zoo3's own loop.

rl_zoo3 has no plugin hook: ``register()`` adds our algorithms to its ``ALGOS`` dict, our samplers
to its hyperparameter-optimisation tables, and ``critic_learning_rate`` to the keys whose
``lin_<value>`` strings it turns into schedules. ``run_zoo("train", argv)`` then runs
``rl_zoo3.train`` with ``--conf-file`` pointing at our packaged config of ``--algo`` unless one is
given; every other flag passes through (``-n``, ``--seed``, ``-optimize``, ``--eval-freq``...).

    sb3-hopper zoo train --algo reinforce --env Hopper-v4 -n 100000 --seed 0
    sb3-hopper zoo enjoy --algo reinforce --env Hopper-v4 --folder logs --no-render -n 5000
"""

import sys
from collections.abc import Callable, Sequence
from typing import Any

from torch import nn

from sb3_hopper import registry
from sb3_hopper.common.config import SCHEDULE_KEYS, LinearSchedule
from sb3_hopper.common.extras import install_command, require
from sb3_hopper.configs import config_path
from sb3_hopper.registry import SAC

INSTALL_HINT = f"sb3-hopper zoo needs rl_zoo3: {install_command('zoo')}"

_NET_ARCH = {"small": [64, 64], "medium": [256, 256]}
_ACTIVATION = {"tanh": nn.Tanh, "relu": nn.ReLU}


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
            hyperparams = original(hyperparams)
            for key in SCHEDULE_KEYS:
                value = hyperparams.get(key)
                if isinstance(value, str) and value.startswith("lin_"):
                    hyperparams[key] = LinearSchedule(float(value.split("_", 1)[1]))
            return hyperparams

        _preprocess_schedules._sb3_hopper = True  # type: ignore[attr-defined]
        manager._preprocess_schedules = staticmethod(_preprocess_schedules)  # type: ignore[method-assign,assignment]


def _with_default_config(argv: list[str]) -> list[str]:
    if any(arg in ("--conf-file", "-conf", "--conf") or arg.startswith("--conf-file=") for arg in argv):
        return argv
    algo = next((argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--algo"), None)
    if algo in registry.CONFIG_NAMES:
        return [*argv, "--conf-file", str(config_path(algo))]
    return argv


def run_zoo(command: str, argv: Sequence[str]) -> int:
    """
    Run rl_zoo3's ``train`` or ``enjoy`` with our algorithms registered.

    :param command: ``"train"`` or ``"enjoy"``
    :param argv: rl_zoo3's arguments
    :return: the exit status
    """
    try:
        require("rl_zoo3", "zoo", "sb3-hopper zoo")
    except ImportError as error:
        print(error, file=sys.stderr)
        return 2
    register()
    args = _with_default_config(list(argv)) if command == "train" else list(argv)
    saved_argv = sys.argv
    sys.argv = [f"rl_zoo3 {command}", *args]
    try:
        if command == "train":
            from rl_zoo3.train import train

            train()
        else:
            from rl_zoo3.enjoy import enjoy

            enjoy()
    finally:
        sys.argv = saved_argv
    return 0
