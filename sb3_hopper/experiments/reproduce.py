"""The report's protocol: every row x seed trained, its best weights re-evaluated, a table and a figure.

For each (row, seed): train for ``timesteps`` with an :class:`~sb3_hopper.callbacks.AUCEvalCallback`
(``eval_episodes`` deterministic episodes every ``eval_freq`` steps, and once at the start), keep the
best weights, then evaluate them for ``final_episodes`` episodes on a fresh env. A run is written to
``OUT/runs/ROW/seedS/`` in one rename of a finished temporary folder, so a table never reads a
half-written run, and a rerun skips the runs that are there.
"""

import json
import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sb3_hopper.callbacks.auc_eval import EVAL_ENVS

ENV_ID = "Hopper-v4"


@dataclass(frozen=True)
class Row:
    """A row of the table: its name (a config entry of ours, or an SB3 class in lower case), label and the report's numbers."""

    name: str
    label: str
    report: tuple[float, float, float, float] | None = None  # the report's performance mean, std, AUC mean, std


# The report's six rows (its table), then the other algorithms of the tutorial page as optional rows
REPORT_ROWS = (
    Row("gae_reinforce", "REINFORCE with GAE", (1521, 30, 41, 13)),
    Row("reinforce", "REINFORCE without GAE", (1508, 38, 28, 7)),
    Row("one_step_ac_online", "one-step actor-critic, online", (867, 77, 40, 14)),
    Row("one_step_ac", "one-step actor-critic, offline", (1112, 5, 48, 4)),
    Row("sac_auto", "SAC, auto-tuned alpha", (3685, 23, 79, 26)),
    Row("sac_fixed", "SAC, fixed alpha", (4001, 38, 80, 41)),
)
# The SAC rows on the SBX engine (Protocol.sac_backend="sbx"): their results go under these names
SBX_ROWS = tuple(
    Row(f"{row.name}_sbx", f"{row.label} (SBX engine)", row.report) for row in REPORT_ROWS if row.name.startswith("sac")
)
# sb3-hopper's tuned settings of the on-policy rows (zoo_configs/*_tuned.yml), next to the report's numbers
TUNED_ROWS = tuple(
    Row(f"{row.name}_tuned", f"{row.label}, tuned", row.report) for row in REPORT_ROWS if not row.name.startswith("sac")
)
EXTRA_ROWS = (Row("a2c", "SB3 A2C (its defaults)"), Row("ppo", "SB3 PPO (its defaults)"), Row("td3", "SB3 TD3 (its defaults)"))
ROWS = {row.name: row for row in REPORT_ROWS + TUNED_ROWS + EXTRA_ROWS}  # the rows one can run
LABELS = {row.name: row for row in REPORT_ROWS + TUNED_ROWS + EXTRA_ROWS + SBX_ROWS}  # the rows a results folder can hold


@dataclass(frozen=True)
class Protocol:
    """The report's protocol: 100k steps, 20 evaluation episodes every 1000 steps, 50 for the best weights, 5 seeds."""

    env_id: str = ENV_ID
    timesteps: int = 100_000
    eval_freq: int = 1000
    eval_episodes: int = 20
    final_episodes: int = 50
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    rows: tuple[str, ...] = tuple(row.name for row in REPORT_ROWS)
    extra: dict[str, Any] = field(default_factory=dict)  # entry overrides for every row (e.g. buffer_size)
    vec_env: str = "dummy"  # the VecEnv backend of every run, training and evaluation (sb3_hopper.common.vec_env)
    # Evaluation envs stepped at once (one policy forward for all of them a step); SB3's evaluate_policy gives each
    # env its share of the episodes, so the returns are those of a sequential evaluation (1: one env, one at a time)
    eval_envs: int = EVAL_ENVS
    sac_backend: str = "sb3"  # the engine of the SAC rows: "sb3" (ReportSAC) or "sbx" (ReportSBXSAC)
    device: str = "cpu"  # the torch device of the models (the Ray backend gives "cuda" to SAC tasks it gives a GPU)


# A few minutes here, every file produced
QUICK = Protocol(timesteps=2000, eval_freq=1000, eval_episodes=2, final_episodes=3, seeds=(0, 1))


def run_dir(out: Path, row: str, seed: int) -> Path:
    """The folder of a finished run."""
    return out / "runs" / row / f"seed{seed}"


def result_row(row: str, protocol: Protocol) -> str:
    """The name a row's results go under: a SAC row on the SBX engine gets ``_sbx`` (both engines fit in one folder)."""
    return f"{row}_sbx" if row.startswith("sac") and protocol.sac_backend == "sbx" else row


def _overrides(row: str, protocol: Protocol) -> dict[str, Any] | None:
    """The protocol's entry overrides that this row accepts: its class's arguments and the zoo keys (``n_envs``,
    ``normalize``...); a SAC buffer size leaves REINFORCE alone."""
    from sb3_hopper.common.config import ALGOS, ZOO_KEYS, constructor_parameters

    accepted = {*constructor_parameters(ALGOS[row]), *ZOO_KEYS}
    return {key: value for key, value in protocol.extra.items() if key in accepted} or None


def _entry(row: str, protocol: Protocol) -> Any:
    """The config entry of one of our rows, with the protocol's overrides; None for an SB3 row."""
    from sb3_hopper.common.config import ALGOS, load_entry

    if row not in ALGOS:
        return None
    entry = load_entry(row, protocol.env_id, overrides=_overrides(row, protocol))
    return replace(entry, vec_env=protocol.vec_env, sac_backend=protocol.sac_backend)


def _eval_env(row: str, protocol: Protocol, seed: int, episodes: int) -> Any:
    """An evaluation VecEnv of a row for ``episodes`` episodes: ``protocol.eval_envs`` envs from ``seed`` on, or one
    an episode where there are fewer (an env without an episode to run would step for nothing); frozen
    normalisation when the entry normalizes."""
    from sb3_hopper.common.vec_env import make_vec_env

    n_envs = min(protocol.eval_envs, episodes)
    entry = _entry(row, protocol)
    if entry is None:
        return make_vec_env(protocol.env_id, n_envs=n_envs, seed=seed, vec_env=protocol.vec_env)
    return entry.make_env(seed=seed, n_envs=n_envs, training=False)


def _make_model(row: str, protocol: Protocol, seed: int) -> Any:
    """The model of a row on its training env: our config entry, or an SB3 class with its defaults."""
    import stable_baselines3

    from sb3_hopper.common.vec_env import make_vec_env

    entry = _entry(row, protocol)
    if entry is not None:
        return entry.make_model(entry.make_env(seed=seed), seed=seed, device=protocol.device)
    cls = getattr(stable_baselines3, row.upper())
    env = make_vec_env(protocol.env_id, seed=seed, vec_env=protocol.vec_env)
    return cls("MlpPolicy", env, seed=seed, device=protocol.device)


# Timesteps trained by the runs of this process tree, shown by the parent's progress bar (set in each worker)
_STEPS: Any = None
_STEP_REPORT = 500


def _count_steps_callback() -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class CountSteps(BaseCallback):
        """Adds the run's timesteps to the shared counter every few hundred steps."""

        def __init__(self) -> None:
            super().__init__()
            self._reported = 0

        def _on_step(self) -> bool:
            if _STEPS is not None and self.num_timesteps - self._reported >= _STEP_REPORT:
                with _STEPS.get_lock():
                    _STEPS.value += self.num_timesteps - self._reported
                self._reported = self.num_timesteps
            return True

    return CountSteps()


def _init_worker(counter: Any) -> None:
    global _STEPS
    _STEPS = counter


def train_run(row: str, seed: int, protocol: Protocol, out: Path, progress_bar: bool = False) -> dict[str, Any]:
    """Train one (row, seed), re-evaluate its best weights, write its folder; skipped when already there."""
    import torch as th
    from stable_baselines3.common.evaluation import evaluate_policy

    from sb3_hopper.callbacks import AUCEvalCallback

    final = run_dir(out, result_row(row, protocol), seed)
    if (final / "result.json").is_file():
        return json.loads((final / "result.json").read_text())
    th.set_num_threads(1)
    work = final.parent / f".{final.name}.tmp"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    model = _make_model(row, protocol, seed)
    evaluation = AUCEvalCallback(
        _eval_env(row, protocol, seed + 10_000, protocol.eval_episodes),
        eval_freq=protocol.eval_freq,
        n_eval_episodes=protocol.eval_episodes,
        eval_at_start=True,
        log_path=str(work),
        best_model_save_path=str(work),
        verbose=0,
    )
    start = time.perf_counter()
    model.learn(protocol.timesteps, callback=[evaluation, _count_steps_callback()], progress_bar=progress_bar)
    train_seconds = time.perf_counter() - start

    # The best weights, evaluated on an env of another seed
    best = type(model).load(work / "best_model.zip", device="cpu")
    final_env = _eval_env(row, protocol, seed + 20_000, protocol.final_episodes)
    if (work / "best_model_vecnormalize.pkl").is_file():
        from stable_baselines3.common.vec_env import VecNormalize

        final_env = VecNormalize.load(str(work / "best_model_vecnormalize.pkl"), final_env.venv)
        final_env.training, final_env.norm_reward = False, False
    returns, _ = evaluate_policy(best, final_env, n_eval_episodes=protocol.final_episodes, return_episode_rewards=True)
    auc, auc_normalized = evaluation.auc
    result = {
        "row": result_row(row, protocol),
        "seed": seed,
        "env": protocol.env_id,
        "timesteps": int(model.num_timesteps),
        "performance": float(np.mean(returns)),
        "performance_std": float(np.std(returns)),
        "final_episodes": protocol.final_episodes,
        "eval_envs": protocol.eval_envs,
        "best_eval_mean": float(evaluation.best_mean_reward),
        "auc": auc,
        "auc_normalized": auc_normalized,
        "evaluations": len(evaluation.timesteps),
        "train_seconds": round(train_seconds, 1),
        "eval_seconds": round(evaluation.eval_seconds, 1),  # the evaluations' share of train_seconds
    }
    (work / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    shutil.rmtree(final, ignore_errors=True)
    os.replace(work, final)  # the run appears whole, or not at all
    return result


def _worker(row: str, seed: int, protocol: Protocol, out: str, progress_bar: bool = False) -> dict[str, Any]:
    try:
        return train_run(row, seed, protocol, Path(out), progress_bar=progress_bar)
    except Exception:
        return {"row": row, "seed": seed, "error": traceback.format_exc(limit=5)}


def plan(protocol: Protocol, out: Path) -> list[tuple[str, int]]:
    """The (row, seed) runs still to do."""
    return [
        (row, seed)
        for row in protocol.rows
        for seed in protocol.seeds
        if not (run_dir(out, result_row(row, protocol), seed) / "result.json").is_file()
    ]


def calibrate(protocol: Protocol, steps: int = 600) -> dict[str, float]:
    """Training steps per second of each row on a short run (SAC with its updates starting at once)."""
    import torch as th

    th.set_num_threads(1)
    rates = {}
    for row in protocol.rows:
        quick = replace(
            protocol,
            extra={**protocol.extra, **({"start_steps": 100, "learning_starts": 100} if row.startswith("sac") else {})},
        )
        model = _make_model(row, quick, seed=0)
        model.learn(100)
        start = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates[row] = steps / (time.perf_counter() - start)
    return rates


def reproduce(
    protocol: Protocol,
    out: Path,
    workers: int | None = None,
    echo: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """
    Run every missing (row, seed) of ``protocol`` into ``out``, ``workers`` at a time, then write the table and figure.

    :return: the results of the runs (finished earlier ones included); failures have an ``error`` key
    """
    todo, results = start(protocol, out)
    echo(f"{len(results)} runs already there, {len(todo)} to run on {workers or os.cpu_count()} workers")
    import multiprocessing

    from tqdm.auto import tqdm

    show = bool(todo) and sys.stderr.isatty()
    bar = tqdm(total=len(todo), desc="runs", unit="run", disable=not show)
    if (workers or os.cpu_count() or 1) == 1:
        for row, seed in todo:
            bar.set_postfix_str(f"{row} seed {seed}")
            result = _worker(row, seed, protocol, str(out), show)
            results.append(result)
            bar.update()
    else:
        counter = multiprocessing.Value("q", 0)
        total_steps = len(todo) * protocol.timesteps
        with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker, initargs=(counter,)) as pool:
            pending: set[Future] = {pool.submit(_worker, row, seed, protocol, str(out)) for row, seed in todo}
            last = ""
            try:
                while pending:
                    finished, pending = wait(pending, timeout=2.0, return_when=FIRST_COMPLETED)
                    for future in finished:
                        result = future.result()
                        results.append(result)
                        bar.update()
                        if "error" not in result:
                            last = f"; last: {result['row']} seed {result['seed']} {result['performance']:.0f}"
                    # The running runs' steps, over all runs still to do
                    bar.set_postfix_str(f"steps {counter.value}/{total_steps}{last}")
            except KeyboardInterrupt:
                for future in pending:
                    future.cancel()
                raise
    bar.close()
    return finish(out, results, echo)


def start(protocol: Protocol, out: Path) -> tuple[list[tuple[str, int]], list[dict[str, Any]]]:
    """Write ``protocol.json`` into ``out``; return the runs still to do and the results of those already there."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "protocol.json").write_text(json.dumps(asdict(protocol), indent=2) + "\n")
    todo = plan(protocol, out)
    done = [(row, seed) for row in protocol.rows for seed in protocol.seeds if (row, seed) not in todo]
    return todo, [
        json.loads((run_dir(out, result_row(row, protocol), seed) / "result.json").read_text()) for row, seed in done
    ]


def finish(out: Path, results: list[dict[str, Any]], echo: Callable[[str], None] = print) -> list[dict[str, Any]]:
    """Report the failed runs, write the table and figure of the finished ones; return ``results``."""
    failures = [result for result in results if "error" in result]
    for result in failures:
        echo(f"run {result['row']} seed {result['seed']} failed:\n{result['error']}")
    if len(failures) < len(results):
        from sb3_hopper.experiments.report import write_plot, write_table

        write_table(out)
        write_plot(out)
    echo(f"{len(results) - len(failures)} runs done, {len(failures)} failed; results in {out}")
    return results


def dry_run(protocol: Protocol, out: Path, workers: int | None, echo: Callable[[str], None] = print) -> None:
    """Print the runs still to do and an estimate of their training time from a short calibration."""
    todo = plan(protocol, out)
    n_workers = workers or os.cpu_count() or 1
    echo(f"env {protocol.env_id}; {protocol.timesteps} steps per run; evaluation: {protocol.eval_episodes} episodes every "
         f"{protocol.eval_freq} steps and at the start; best weights: {protocol.final_episodes} episodes")  # fmt: skip
    echo(f"rows: {', '.join(protocol.rows)}; seeds: {', '.join(map(str, protocol.seeds))}; {len(todo)} runs to do")
    rates = calibrate(replace(protocol, rows=tuple(sorted({row for row, _ in todo}))))
    total = sum(protocol.timesteps / rates[row] for row, _ in todo)
    for row in sorted(rates):
        count = sum(1 for r, _ in todo if r == row)
        minutes = protocol.timesteps / rates[row] / 60
        echo(f"  {row}: {count} runs, ~{rates[row]:.0f} training steps/s here, ~{minutes:.1f} min a run")
    echo(f"estimated: ~{total / n_workers / 60:.0f} min of training on {n_workers} workers (evaluations come on top)")


def parse_rows(names: Sequence[str]) -> tuple[str, ...]:
    """Row names checked against ``ROWS``: a ValueError lists the available ones."""
    unknown = [name for name in names if name not in ROWS]
    if unknown:
        raise ValueError(f"unknown rows {unknown}: available are {', '.join(ROWS)}")
    return tuple(names)
