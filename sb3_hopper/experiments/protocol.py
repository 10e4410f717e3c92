"""The report's protocol and its rows: what one (row, seed) run of ``reproduce`` trains and measures, and where it goes.

For each (row, seed): train for ``timesteps`` with an :class:`~sb3_hopper.callbacks.AUCEvalCallback`
(``eval_episodes`` deterministic episodes every ``eval_freq`` steps, and once at the start), keep the
best weights, then evaluate them for ``final_episodes`` episodes on fresh envs: :func:`run_spec` turns
that into the :class:`~sb3_hopper.run.RunSpec` of the run. A row is a record of :mod:`sb3_hopper.registry`.
"""

import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

from sb3_hopper import registry
from sb3_hopper.callbacks.auc_eval import EVAL_ENVS
from sb3_hopper.configs import RunOptions
from sb3_hopper.run import RunSpec, accepted_overrides, build

ENV_ID = "Hopper-v4"


# The rows one can run: every record of the registry but the SAC entries' SBX records (a SAC row runs on
# Protocol.sac_backend); a record of another engine's own class (crossq_zoo) is a row of its own
ROWS = tuple(name for name, algo in registry.REGISTRY.items() if algo.family != registry.SAC or algo.engine == "sb3")
# SB3's A2C, PPO and TD3 with their defaults, and DDPG with rl_zoo3's settings (--extra-rows)
EXTRA_ROWS = registry.SB3_NAMES


@dataclass(frozen=True)
class Protocol:
    """The report's protocol: 100k steps, 20 evaluation episodes every 1000 steps, 50 for the best weights, 5 seeds."""

    env_id: str = ENV_ID
    timesteps: int = 100_000
    eval_freq: int = 1000
    eval_episodes: int = 20
    final_episodes: int = 50
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    rows: tuple[str, ...] = registry.REPORT_NAMES
    extra: dict[str, Any] = field(default_factory=dict)  # entry overrides for every row (e.g. buffer_size)
    vec_env: str = "dummy"  # the VecEnv backend of every run, training and evaluation (sb3_hopper.common.vec_env)
    # Evaluation envs stepped at once (one policy forward for all of them a step); SB3's evaluate_policy gives each
    # env its share of the episodes, so the returns are those of a sequential evaluation (1: one env, one at a time)
    eval_envs: int = EVAL_ENVS
    sac_backend: str = "sb3"  # the engine of the SAC rows: "sb3" (ReportSAC) or "sbx" (ReportSBXSAC)
    device: str = "cpu"  # the torch device of the models (the Ray backend gives "cuda" to SAC tasks it gives a GPU)
    # Timesteps between measurements of an on-policy update into each such run's diagnostics.csv (0: none). It only
    # measures (a run trains the same with it), so a run made without it is reused, and the SAC rows have none
    diagnostics_freq: int = 0
    # Timesteps between checkpoints of each run (0: none): a run stopped mid-way (a killed process, a session's end)
    # resumes from its last checkpoint at the next call. It changes no result of a run that is not stopped
    checkpoint_freq: int = 50_000


# A few minutes here, every file produced
QUICK = Protocol(timesteps=2000, eval_freq=1000, eval_episodes=2, final_episodes=3, seeds=(0, 1))


def run_dir(out: Path, row: str, seed: int) -> Path:
    """The folder of a finished run."""
    return out / "runs" / row / f"seed{seed}"


def run_spec(row: str, seed: int, protocol: Protocol) -> RunSpec:
    """The run of one (row, seed) under ``protocol``: the overrides that the row accepts, an evaluation at the start."""
    return RunSpec(
        algo=row,
        env_id=protocol.env_id,
        seed=seed,
        timesteps=protocol.timesteps,
        overrides=accepted_overrides(result_row(row, protocol), protocol.extra),  # its engine's class
        options=RunOptions(vec_env=protocol.vec_env, engine=protocol.sac_backend, device=protocol.device),
        eval_freq=protocol.eval_freq,
        eval_episodes=protocol.eval_episodes,
        eval_at_start=True,
        final_episodes=protocol.final_episodes,
        eval_envs=protocol.eval_envs,
        diagnostics_freq=protocol.diagnostics_freq if _on_policy(row, protocol) else 0,
        checkpoint_freq=protocol.checkpoint_freq,
    )


def _on_policy(row: str, protocol: Protocol) -> bool:
    return issubclass(registry.on_engine(row, protocol.sac_backend).algo_class, OnPolicyAlgorithm)


def result_row(row: str, protocol: Protocol) -> str:
    """The name a row's results go under: a SAC row on the SBX engine gets its engine's record (both fit in one folder)."""
    return registry.on_engine(row, protocol.sac_backend).name


def parse_rows(names: Sequence[str]) -> tuple[str, ...]:
    """Row names checked against ``ROWS``: a ValueError lists the available ones."""
    unknown = [name for name in names if name not in ROWS]
    if unknown:
        raise ValueError(f"unknown rows {unknown}: available are {', '.join(ROWS)}")
    return tuple(names)


def check_protocol(protocol: Protocol) -> None:
    """
    Fail before anything is trained or written: an entry override (``-p``) that none of the rows takes (it would be
    dropped from every run in silence), or a value that a row's entry or class rejects (else each run would fail on its
    own). Each row's model is built once, untrained: here, or for the SBX engine's rows in a fresh interpreter (building
    one starts JAX, whose threads must not be running in a process that forks: the workers, or this check's child).

    :raises ValueError: naming the override or value and what is accepted
    """
    for name, values in (("seeds", protocol.seeds), ("rows", protocol.rows)):
        repeated = sorted({value for value in values if list(values).count(value) > 1}, key=str)
        if repeated:
            raise ValueError(f"{name}={list(values)} names {', '.join(map(str, repeated))} twice: give each once")
    if not protocol.rows or not protocol.seeds:
        raise ValueError(f"rows={list(protocol.rows)}, seeds={list(protocol.seeds)}: expected one row and one seed at least")
    if protocol.timesteps < protocol.eval_freq:
        raise ValueError(
            f"timesteps={protocol.timesteps} is below eval_freq={protocol.eval_freq}: a run would be scored on its "
            "untrained weights (its only evaluation is the one at the start); give timesteps >= eval_freq"
        )
    if "n_timesteps" in protocol.extra:  # an entry key every row takes, and a reproduction gives them all its own
        raise ValueError(
            f"override n_timesteps={protocol.extra['n_timesteps']!r} is not taken by reproduce: every run trains "
            "--timesteps steps; give --timesteps"
        )
    targets = {row: result_row(row, protocol) for row in protocol.rows}
    for key, value in protocol.extra.items():
        if not any(accepted_overrides(target, {key: value}) for target in targets.values()):
            raise ValueError(
                f"override {key}={value!r} is taken by none of the rows {', '.join(targets.values())}: "
                f"expected an argument of one of their classes or a zoo key"
                + (" (the SBX engine's own arguments need --sac-backend sbx)" if protocol.sac_backend == "sb3" else "")
            )
    on_jax = tuple(row for row in protocol.rows if registry.on_engine(row, protocol.sac_backend).engine == "sbx")
    _build_rows(replace(protocol, rows=tuple(row for row in protocol.rows if row not in on_jax)))
    if on_jax:
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            pool.submit(_build_rows, replace(protocol, rows=on_jax)).result()  # re-raises the child's error here


def _build_rows(protocol: Protocol) -> None:
    for row in protocol.rows:
        _, env, _ = build(run_spec(row, protocol.seeds[0], protocol))
        env.close()


def counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1: ``counted(1, "worker")`` is ``"1 worker"``."""
    return f"{n} {noun}{'' if n == 1 else 's'}"
