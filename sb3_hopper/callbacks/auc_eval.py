"""An EvalCallback that counts environment timesteps and logs the area under the evaluation curve."""

import csv
import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, VecNormalize, sync_envs_normalization

from sb3_hopper.common.files import write_atomically

# Evaluation envs stepped at once by sb3-hopper's runs (train, reproduce): one policy forward a step for all of
# them; evaluate_policy gives each env its share of the episodes, so the returns are a sequential evaluation's.
# bench/eval_cost.py measured the cost of an evaluation for 1, 5, 10 and 20 envs.
EVAL_ENVS = 10

# numpy.trapz is gone in NumPy 2.4; numpy.trapezoid arrived in 2.0
_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # type: ignore[attr-defined]

# The report's AUC unit, as we infer it (the report does not state it): ``auc`` (return x timesteps) divided by this.
# Its figures fit it: its 41 for REINFORCE with GAE is an average return of about 410 over the first 100k steps
# (410 x 100_000 / 1_000_000), its 79 for SAC one of 790.
REPORT_AUC_SCALE = 1_000_000


def report_auc(auc: float) -> float:
    """
    An ``auc`` (return x timesteps, see :func:`curve_auc`) in the report's unit: ``auc / REPORT_AUC_SCALE``.

    :param auc: the trapezoid integral of the mean evaluation return over timesteps
    :return: that in the report's unit (an average return of 410 over 100k steps gives 41)
    """
    return float(auc) / REPORT_AUC_SCALE


def curve_auc(timesteps: Any, mean_returns: Any) -> tuple[float, float]:
    """
    Area under a learning curve.

    :param timesteps: evaluation timesteps, increasing
    :param mean_returns: mean evaluation return at each of them
    :return: ``(auc, auc_normalized)``: the trapezoid integral of the mean return over timesteps (return x
        timesteps), and that divided by the timestep span, i.e. the average return over the curve (return
        units; for a single point, that point's return)
    """
    t = np.asarray(timesteps, dtype=np.float64)
    y = np.asarray(mean_returns, dtype=np.float64)
    if t.shape != y.shape or t.ndim != 1 or len(t) == 0:
        raise ValueError(f"timesteps and mean_returns must be 1-D of the same length >= 1, got {t.shape} and {y.shape}")
    if len(t) == 1:
        return 0.0, float(y[0])
    if np.any(np.diff(t) <= 0):
        raise ValueError("timesteps must be strictly increasing")
    auc = float(_trapezoid(y, t))
    return auc, auc / float(t[-1] - t[0])


def same_space(space: spaces.Space, other: spaces.Space) -> bool:
    """Whether two spaces are alike for a policy: equal, or Boxes of one shape and bounds (their dtypes aside: EnvPool's
    are float64 where gymnasium's are float32)."""
    if isinstance(space, spaces.Box) and isinstance(other, spaces.Box):
        return (
            space.shape == other.shape
            and np.array_equal(space.low, other.low, equal_nan=True)
            and np.array_equal(space.high, other.high, equal_nan=True)
        )
    return space == other


# Observations of best_probe: the saved best model's actions on them are checked again after a load
PROBE_SIZE = 8


def _clock(seconds: float) -> str:
    """A duration as ``45s``, ``8m20s`` or ``1h02m``."""
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"


class AUCEvalCallback(EvalCallback):
    """
    SB3's ``EvalCallback``, counting **environment timesteps** and keeping the whole learning curve.

    Differences from ``EvalCallback``:

    * the positional parameters are ``EvalCallback``'s, in its order (``eval_env, callback_on_new_best,
      callback_after_eval, n_eval_episodes, eval_freq, log_path, best_model_save_path, deterministic,
      render, verbose, warn``); this class's own (``eval_at_start``, ``n_eval_envs``, ``seed``) are
      keyword-only;
    * ``n_eval_episodes`` defaults to 20 (the report's protocol), not 5;
    * ``eval_freq`` (default 10_000, as SB3's) counts environment timesteps, whatever the number of
      training envs, where SB3's counts calls of the callback (``env.step`` calls, ``n_envs`` timesteps
      each); an evaluation runs at the first step at or past each multiple of ``eval_freq``;
      ``eval_at_start=True`` adds one at the start of training;
    * the curve (timesteps, per-episode returns and lengths) is kept in memory even without ``log_path``
      (``timesteps``, ``results``, ``ep_lengths``, ``auc``), and with ``log_path`` written to
      ``evaluations.npz`` (SB3's keys, plus ``auc`` and ``auc_normalized``) and ``evaluations.csv``;
    * ``eval_seconds`` adds up the wall-clock time of the evaluations;
    * logs ``eval/mean_reward``, ``eval/std_reward``, ``eval/mean_ep_length``, ``eval/auc`` (the
      trapezoid integral of the mean return over timesteps, return x timesteps) and ``eval/auc_normalized``
      (that divided by the timestep span: the average return over the curve, return units); the report's
      unit is ``auc / REPORT_AUC_SCALE`` (:func:`report_auc`);
    * with ``best_model_save_path``, saves ``best_model.zip`` and, when training uses ``VecNormalize``,
      its statistics as ``best_model_vecnormalize.pkl``; ``best_probe`` keeps the saved policy's
      deterministic actions on fixed observations, and ``check_best(loaded)`` compares a loaded model's
      with them (a model class whose ``load`` does not restore what it saved fails there, instead of having
      other weights scored as the best);
    * an ``eval_env`` of several envs is evaluated in one loop, one policy forward for all of them a
      step (SB3's ``evaluate_policy``, which gives env ``i`` ``(n_eval_episodes + i) // n_envs`` episodes
      so that short episodes are not over-counted): the returns have the distribution of a sequential
      evaluation, at a fraction of its cost (``EVAL_ENVS``, the count sb3-hopper's runs use);
    * ``eval_env`` may be an env id (built with ``make_vec_env``, ``n_eval_envs`` copies evaluated in
      parallel; wrapped in a frozen ``VecNormalize`` when training normalizes), so rl_zoo3 configs can
      name it in their ``callback`` list.

    Calling ``on_training_end`` twice (rl_zoo3 does) changes nothing.

    :param eval_env: The environment used for evaluation, or its env id
    :param callback_on_new_best: Callback to trigger when there is a new best model according to the ``mean_reward``
    :param callback_after_eval: Callback to trigger after every evaluation
    :param n_eval_episodes: The number of episodes to test the agent (default 20, SB3's is 5)
    :param eval_freq: Evaluate the agent every ``eval_freq`` environment timesteps (SB3's: calls of the callback)
    :param log_path: Path to a folder where the evaluations (``evaluations.npz``, ``evaluations.csv``) will be saved
    :param best_model_save_path: Path to a folder where the best model according to performance on the eval env will be saved
    :param deterministic: Whether the evaluation should use a stochastic or deterministic actions
    :param render: Whether to render or not the environment during evaluation
    :param verbose: Verbosity level: 0 for no output, 1 for indicating information about evaluation results
    :param warn: Passed to ``evaluate_policy`` (warns if ``eval_env`` has not been wrapped with a Monitor wrapper)
    :param eval_at_start: Whether to evaluate once at the start of training (keyword-only)
    :param n_eval_envs: Number of evaluation envs when ``eval_env`` is an env id (keyword-only)
    :param seed: Seed of the evaluation envs when ``eval_env`` is an env id (keyword-only)
    """

    def __init__(
        self,
        eval_env: gym.Env | VecEnv | str,
        callback_on_new_best: BaseCallback | None = None,
        callback_after_eval: BaseCallback | None = None,
        n_eval_episodes: int = 20,
        eval_freq: int = 10_000,
        log_path: str | None = None,
        best_model_save_path: str | None = None,
        deterministic: bool = True,
        render: bool = False,
        verbose: int = 1,
        warn: bool = True,
        *,
        eval_at_start: bool = False,
        n_eval_envs: int = 1,
        seed: int | None = None,
    ):
        for name, callback in (("callback_on_new_best", callback_on_new_best), ("callback_after_eval", callback_after_eval)):
            if callback is not None and not isinstance(callback, BaseCallback):
                raise TypeError(
                    f"{name}={callback!r} is invalid: expected a BaseCallback or None (the parameters follow "
                    "EvalCallback's order: pass eval_freq and n_eval_episodes by keyword)"
                )
        if not (isinstance(eval_freq, (int, np.integer)) and eval_freq >= 1):
            raise ValueError(f"eval_freq={eval_freq!r} is invalid: expected a number of timesteps >= 1")
        if not (isinstance(n_eval_episodes, (int, np.integer)) and n_eval_episodes >= 1):
            raise ValueError(f"n_eval_episodes={n_eval_episodes!r} is invalid: expected an integer >= 1")
        if isinstance(eval_env, str):
            eval_env = make_vec_env(eval_env, n_envs=n_eval_envs, seed=seed)
        super().__init__(
            eval_env,
            callback_on_new_best=callback_on_new_best,
            callback_after_eval=callback_after_eval,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            log_path=log_path,
            best_model_save_path=best_model_save_path,
            deterministic=deterministic,
            render=render,
            verbose=verbose,
            warn=warn,
        )
        self.eval_at_start = eval_at_start
        self.csv_path = None if log_path is None else os.path.join(log_path, "evaluations.csv")
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []
        self.ep_lengths: list[list[int]] = []
        self._next_eval = eval_freq
        self.eval_seconds = 0.0  # wall-clock time spent in evaluations
        self._started: tuple[float, int] | None = None  # when learn() started, and at which timestep
        # (observations, deterministic actions) of the best model when it was saved; None before, or for an
        # observation space other than a Box
        self.best_probe: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def auc(self) -> tuple[float, float]:
        """``(auc, auc_normalized)`` of the curve so far (see :func:`curve_auc`)."""
        return curve_auc(self.timesteps, [np.mean(returns) for returns in self.results])

    def _init_callback(self) -> None:
        # A mismatch fails here, at the start of training, not at the first evaluation
        for name in ("observation_space", "action_space"):
            theirs, ours = getattr(self.eval_env, name), getattr(self.model, name)
            if not same_space(theirs, ours):
                raise ValueError(
                    f"eval_env's {name.replace('_', ' ')} {theirs} is not the model's {ours}: evaluate on envs like "
                    "the training env"
                )
        if self.model.get_vec_normalize_env() is not None and not isinstance(self.eval_env, VecNormalize):
            # Training normalizes: evaluate through frozen statistics, synced before each evaluation
            self.eval_env = VecNormalize(self.eval_env, training=False, norm_reward=False)
        super()._init_callback()
        # The model's count (the callback's own is set at the first step): a continued or resumed learn() keeps its schedule
        self._next_eval = (self.model.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_training_start(self) -> None:
        self._started = (time.perf_counter(), self.num_timesteps)
        if self.eval_at_start and not self.timesteps:
            self._evaluate()

    def _on_step(self) -> bool:
        if self.num_timesteps < self._next_eval:
            return True
        # The next multiple of eval_freq after this step
        self._next_eval = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        return self._evaluate()

    def _progress(self) -> str:
        """``", 1m05s elapsed, ETA 8m20s"`` since learn() started, the ETA from the rate so far (a plain line: the run's
        progress in a log file too, where no progress bar is drawn); empty outside learn()."""
        if self._started is None:
            return ""
        start, first = self._started
        elapsed = time.perf_counter() - start
        total = int(getattr(self.model, "_total_timesteps", 0))
        done = self.num_timesteps - first
        if done <= 0 or total <= self.num_timesteps:
            return f", {_clock(elapsed)} elapsed"
        return f", {_clock(elapsed)} elapsed, ETA {_clock(elapsed * (total - self.num_timesteps) / done)}"

    def _evaluate(self) -> bool:
        if self.model.get_vec_normalize_env() is not None:
            sync_envs_normalization(self.training_env, self.eval_env)
        self._is_success_buffer = []
        start = time.perf_counter()
        episode_rewards, episode_lengths = evaluate_policy(
            self.model,
            self.eval_env,
            n_eval_episodes=self.n_eval_episodes,
            render=self.render,
            deterministic=self.deterministic,
            return_episode_rewards=True,
            warn=self.warn,
            callback=self._log_success_callback,
        )
        self.eval_seconds += time.perf_counter() - start
        assert isinstance(episode_rewards, list) and isinstance(episode_lengths, list)
        self.timesteps.append(self.num_timesteps)
        self.results.append([float(reward) for reward in episode_rewards])
        self.ep_lengths.append([int(length) for length in episode_lengths])
        auc, auc_normalized = self.auc
        mean_reward, std_reward = float(np.mean(episode_rewards)), float(np.std(episode_rewards))
        self.last_mean_reward = mean_reward
        if self.log_path is not None:
            self._write(auc, auc_normalized)

        if self.verbose >= 1:
            print(f"Eval num_timesteps={self.num_timesteps}, episode_reward={mean_reward:.2f} +/- {std_reward:.2f}, "
                  f"auc_normalized={auc_normalized:.2f}{self._progress()}")  # fmt: skip
        self.logger.record("eval/mean_reward", mean_reward)
        self.logger.record("eval/std_reward", std_reward)
        self.logger.record("eval/mean_ep_length", float(np.mean(episode_lengths)))
        self.logger.record("eval/auc", auc)
        self.logger.record("eval/auc_normalized", auc_normalized)
        if self._is_success_buffer:
            self.logger.record("eval/success_rate", float(np.mean(self._is_success_buffer)))
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)

        continue_training = True
        if mean_reward > self.best_mean_reward:
            if self.verbose >= 1:
                print("New best mean reward!")
            if self.best_model_save_path is not None:
                # Each file whole or not at all: a full disk keeps the best model of before, not a truncated one
                folder = Path(self.best_model_save_path)
                write_atomically(folder / "best_model.zip", self.model.save)
                self.best_probe = self._probe()
                vec_normalize = self.model.get_vec_normalize_env()
                if vec_normalize is not None:
                    write_atomically(folder / "best_model_vecnormalize.pkl", lambda path: vec_normalize.save(str(path)))
            self.best_mean_reward = mean_reward
            if self.callback_on_new_best is not None:
                continue_training = self.callback_on_new_best.on_step()
        if self.callback is not None:
            continue_training = continue_training and self._on_event()
        return continue_training

    def _probe(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Fixed observations (standard normal, clipped to the space) and the model's deterministic actions on them."""
        space = self.model.observation_space
        if not isinstance(space, spaces.Box):
            return None
        rng = np.random.default_rng(0)
        observations = np.clip(rng.standard_normal((PROBE_SIZE, *space.shape)), space.low, space.high).astype(space.dtype)
        actions, _ = self.model.predict(observations, deterministic=True)
        return observations, np.asarray(actions)

    def check_best(self, loaded: Any, path: str = "best_model.zip") -> None:
        """
        Check that ``loaded`` (the best model, read back from ``path``) acts as the model that was saved.

        :raises RuntimeError: its deterministic actions on the probe observations differ from the saved model's
        """
        if self.best_probe is None:
            return
        observations, actions = self.best_probe
        again, _ = loaded.predict(observations, deterministic=True)
        if not np.allclose(np.asarray(again, dtype=np.float64), actions.astype(np.float64), rtol=1e-5, atol=1e-6):
            raise RuntimeError(
                f"{path} does not load to the policy it saved: {type(loaded).__name__}.load gave other actions on the "
                "same observations, so the weights it read are not the best ones (a bug of the class's save/load)"
            )

    def _write(self, auc: float, auc_normalized: float) -> None:
        assert self.log_path is not None and self.csv_path is not None
        # Same keys as SB3's evaluations.npz (per-episode returns may vary in count only if n_eval_episodes changes)
        np.savez(
            self.log_path,
            timesteps=np.array(self.timesteps),
            results=np.array(self.results),
            ep_lengths=np.array(self.ep_lengths),
            auc=auc,
            auc_normalized=auc_normalized,
        )
        means = [float(np.mean(returns)) for returns in self.results]
        with open(self.csv_path, "w", newline="") as file:
            writer = csv.writer(file)
            writer.writerow(["timesteps", "mean_reward", "std_reward", "mean_ep_length", "auc", "auc_normalized", "returns"])
            for index, timestep in enumerate(self.timesteps):
                returns, lengths = self.results[index], self.ep_lengths[index]
                auc_so_far, normalized_so_far = curve_auc(self.timesteps[: index + 1], means[: index + 1])
                row = [timestep, means[index], np.std(returns), np.mean(lengths), auc_so_far, normalized_so_far]
                writer.writerow([*row, " ".join(f"{value:.6g}" for value in returns)])
