"""Every algorithm sb3-hopper can train, one record each: the report's rows, the tuned entries, the SAC engines, SB3's.

A name is at once a config entry (``zoo_configs/NAME.yml``), an ``sb3-hopper train`` / rl_zoo3 algorithm
name and a results row of ``reproduce``. What differs between names (the class or engine, the family,
the entry a tuned one derives from, the log interval, the rl_zoo3 sampler, the label in a table) is a
field here, never a convention of the name: adding an algorithm is adding a record.
"""

import difflib
from dataclasses import dataclass
from typing import Any

import stable_baselines3
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_hopper.common.extras import require
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce
from sb3_hopper.sac import sac_class

# The package and the extra of an engine whose classes a record may name (class_name)
_ENGINE_PACKAGES, _ENGINE_EXTRAS = {"sbx": "sbx"}, {"sbx": "jax"}
# Families: what a record's runs need (a SAC run: an engine and, on Ray, perhaps a GPU)
POLICY_GRADIENT, SAC, SB3_BASELINE = "policy-gradient", "sac", "sb3"


@dataclass(frozen=True)
class Algo:
    """
    One algorithm: how to build it, where its settings come from, how results name it.

    :param name: the config entry, CLI name, rl_zoo3 name and results row
    :param label: its label in results tables and figures (a tuned entry's states its rollout unit)
    :param family: ``POLICY_GRADIENT``, ``SAC`` or ``SB3_BASELINE``
    :param cls: the class (a SAC record: None, the class comes from its ``engine``; a record of an optional extra's
        class: None, the class is ``class_name`` of its engine's package)
    :param engine: the engine, ``"sb3"`` or ``"sbx"`` (a SAC record's, or the package of ``class_name``)
    :param config: the packaged config file it reads (``zoo_configs/CONFIG.yml``); None: the class's defaults
    :param derives_from: the report's entry a tuned or other-engine record changes
    :param report: the report's performance mean and std, AUC mean and std, where it is the report's row
    :param log_interval: ``learn()``'s default ``log_interval`` in ``sb3-hopper train``
    :param sampler: rl_zoo3's hyperparameter sampler of the record (a key of ``sb3_hopper.zoo.SAMPLERS``)
    :param class_name: the class of an optional extra's package (``engine``'s: SBX's ``CrossQ``), imported at its
        first use, so that the registry loads without the extra
    """

    name: str
    label: str
    family: str
    cls: type[BaseAlgorithm] | None = None
    engine: str = "sb3"
    config: str | None = None
    derives_from: str | None = None
    report: tuple[float, float, float, float] | None = None
    log_interval: int = 100
    sampler: str | None = None
    class_name: str | None = None

    @property
    def algo_class(self) -> type[BaseAlgorithm]:
        """The class that trains this record (an optional extra's: imported here, or an ImportError naming the extra)."""
        if self.family == SAC:
            return sac_class(self.engine)
        if self.class_name is not None:
            package = require(_ENGINE_PACKAGES[self.engine], _ENGINE_EXTRAS[self.engine], f"the {self.name} entry")
            return getattr(package, self.class_name)
        return self.cls  # type: ignore[return-value]


def _report(
    name: str, label: str, cls: type[BaseAlgorithm] | None, report: tuple[float, float, float, float], **kwargs: Any
) -> Algo:
    """A row of the report's table: its own config entry; no class means the SAC preset."""
    family = SAC if cls is None else POLICY_GRADIENT
    return Algo(name, label, family, cls, config=name, report=report, **kwargs)


_REPORT = (
    _report("gae_reinforce", "REINFORCE with GAE", GAEReinforce, (1521, 30, 41, 13), sampler="gae_reinforce"),
    _report("reinforce", "REINFORCE without GAE", Reinforce, (1508, 38, 28, 7), sampler="reinforce"),
    _report("one_step_ac_online", "one-step actor-critic, online", OneStepActorCritic, (867, 77, 40, 14),
            log_interval=5000, sampler="one_step_ac_online"),
    _report("one_step_ac", "one-step actor-critic, offline", OneStepActorCritic, (1112, 5, 48, 4), sampler="one_step_ac"),
    _report("sac_auto", "SAC, auto-tuned alpha", None, (3685, 23, 79, 26), log_interval=10, sampler="sac"),
    _report("sac_fixed", "SAC, fixed alpha", None, (4001, 38, 80, 41), log_interval=10, sampler="sac"),
)  # fmt: skip
_BY_NAME = {algo.name: algo for algo in _REPORT}


def _variant(name: str, of: str, label: str, report: bool = True, **kwargs: Any) -> Algo:
    """A record derived from the report's entry ``of``: its class, family, log interval and sampler."""
    base = _BY_NAME[of]
    fields: dict[str, Any] = {"cls": base.cls, "config": name, "log_interval": base.log_interval, "sampler": base.sampler}
    fields.update(kwargs)
    return Algo(name, label, base.family, derives_from=of, report=base.report if report else None, **fields)


# sb3-hopper's tuned Hopper settings (zoo_configs/*_tuned.yml, docs/results/tuning.md): the report's
# algorithm, each with its rollout unit in its label
_TUNED = (
    _variant("gae_reinforce_tuned", "gae_reinforce", "REINFORCE with GAE, tuned (8 envs x 32 steps)"),
    _variant("reinforce_tuned", "reinforce", "REINFORCE without GAE, tuned (1 env x 4 complete episodes)"),
    # Not REINFORCE: 32-step windows bootstrapped with V at the cut are an n-step actor-critic (no report row)
    _variant("reinforce_nstep_tuned", "reinforce", "n-step actor-critic, REINFORCE's class (8 envs x 32 steps)",
             report=False),
    _variant("one_step_ac_online_tuned", "one_step_ac_online", "one-step actor-critic, online, tuned (16 envs x 1 step)"),
    _variant("one_step_ac_tuned", "one_step_ac", "one-step actor-critic, offline, tuned (1 env x 1 episode)"),
    # Soft Q-learning with a squashed Gaussian actor and twin critics, as the report's: its schedule and step sizes
    _variant("sac_tuned", "sac_auto", "SAC, tuned (1 gradient step a step, batch 256)"),
)  # fmt: skip
# The SAC entries on SBX's engine (JAX): each entry's own config, results of their own
_ENGINES = tuple(
    _variant(f"{algo.name}_sbx", algo.derives_from or algo.name, f"{algo.label} (SBX engine)", engine="sbx",
             config=algo.config, report=algo.report is not None)
    for algo in _REPORT + _TUNED
    if algo.family == SAC
)  # fmt: skip
# SB3's own algorithms, run under the same protocol: A2C, PPO and TD3 with their defaults (no config entry), and DDPG
# with rl_zoo3's hyperparameters (zoo_configs/ddpg_zoo.yml, copied from rl_zoo3's ddpg.yml), whose exploration noise
# SB3's defaults leave out (no action noise: a deterministic actor that never explores)
_SB3 = (
    *(
        Algo(cls.__name__.lower(), f"SB3 {cls.__name__} (its defaults)", SB3_BASELINE, cls)
        for cls in (stable_baselines3.A2C, stable_baselines3.PPO, stable_baselines3.TD3)
    ),
    Algo("ddpg_zoo", "SB3 DDPG (rl_zoo3's hyperparameters)", SB3_BASELINE, stable_baselines3.DDPG, config="ddpg_zoo"),
)

# SB3's PPO with rl_zoo3's own hyperparameters (zoo_configs/ppo_zoo.yml, copied from rl_zoo3's ppo.yml): the
# same-protocol anchor of the benchmark beyond Hopper (docs/results/benchmark.md)
# SBX's CrossQ with rl_zoo3's own hyperparameters (zoo_configs/crossq_zoo.yml, copied from rl_zoo3's crossq.yml, the
# paper's settings): the same-protocol anchor of SAC at 100k steps (issue 47), on the SBX engine (the jax extra)
_ZOO = (
    Algo("ppo_zoo", "SB3 PPO (rl_zoo3's hyperparameters)", SB3_BASELINE, stable_baselines3.PPO, config="ppo_zoo"),
    Algo("crossq_zoo", "SBX CrossQ (rl_zoo3's hyperparameters)", SB3_BASELINE, engine="sbx", config="crossq_zoo",
         log_interval=10, class_name="CrossQ"),
)  # fmt: skip

REGISTRY: dict[str, Algo] = {algo.name: algo for algo in _REPORT + _TUNED + _ENGINES + _SB3 + _ZOO}
# The report's rows, in its table's order
REPORT_NAMES = tuple(algo.name for algo in _REPORT)
# The names with a packaged config entry of their own engine (what rl_zoo3 accepts)
CONFIG_NAMES = tuple(name for name, algo in REGISTRY.items() if algo.config is not None and algo.engine == "sb3")
# The names whose record is the one of its config entry (what load_entry accepts): those, and the records of another
# engine's class (crossq_zoo), but not NAME_sbx, which is the entry NAME on SBX (load_entry(NAME, engine="sbx"))
ENTRY_NAMES = tuple(
    name for name, algo in REGISTRY.items() if algo.config is not None and (algo.family != SAC or algo.engine == "sb3")
)
# The names `sb3-hopper train` accepts: those, and each SAC record of another engine (``NAME_sbx``: the entry ``NAME``
# on its engine), so that every results row with a config entry is a name to train
TRAIN_NAMES = tuple(name for name, algo in REGISTRY.items() if algo.config is not None)
TUNED_NAMES = tuple(algo.name for algo in _TUNED)
# SB3's algorithms beside the report's rows (`reproduce --extra-rows`)
SB3_NAMES = tuple(algo.name for algo in _SB3)


def get(name: str, choices: tuple[str, ...] | None = None) -> Algo:
    """
    The record of ``name``, or a ValueError listing the accepted names (with the closest as a suggestion).

    :param name: the algorithm's name
    :param choices: the names accepted here (default: every record)
    """
    choices = tuple(REGISTRY) if choices is None else choices
    if name in choices:
        return REGISTRY[name]
    close = difflib.get_close_matches(name, choices, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise ValueError(f"unknown algorithm {name!r}: available are {', '.join(choices)}.{hint}")


def on_engine(name: str, engine: str) -> Algo:
    """The record that runs ``name`` on the SAC ``engine`` (``name`` itself for a record of another family): the one
    of the same config entry."""
    algo = REGISTRY[name]
    if algo.family != SAC or algo.engine == engine:
        return algo
    return next(other for other in REGISTRY.values() if other.family == SAC and other.engine == engine and
                other.config == algo.config)  # fmt: skip
