"""A callback that measures, every so many steps, what an on-policy update does to the policy and its critic."""

import csv
import os
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.utils import obs_as_tensor

# The columns of diagnostics.csv, in order. The training keys are the logger's values of the update measured (those
# it records: grad_norm only where the gradients are clipped); the others are measured here, on the last
# ``n_states`` states the rollouts visited.
COLUMNS = (
    "timesteps",
    "std_mean", "std_min", "std_max",  # the policy's std over the states and action dimensions
    "mean_abs",  # the mean |action mean|: above the action bound, the clipped action no longer moves with the mean
    "out_of_bounds",  # the fraction of action means outside the action space's bounds
    "entropy",  # the policy's mean entropy over the states
    "kl",  # the mean KL(before || after) of the one update, over the states
    "advantage_mean_abs", "advantage_std",  # the rollout's advantages, before any normalisation
    "return_std",  # the spread of the critic's targets in the rollout
    "policy_loss", "entropy_loss", "value_loss", "explained_variance", "grad_norm", "critic_grad_norm",
    "learning_rate",
)  # fmt: skip
_TRAIN_KEYS = COLUMNS[COLUMNS.index("policy_loss") :]  # read from the logger as train/KEY


class PolicyDiagnosticsCallback(BaseCallback):
    """
    Every ``diagnostics_freq`` timesteps, measure one update of an on-policy algorithm (any ``OnPolicyAlgorithm`` with
    an ``ActorCriticPolicy``): at the end of the rollout, the policy's std (its mean and range over states), action
    means and entropy on the last ``n_states`` states the rollouts visited, and the rollout's advantages and returns;
    after the update, the KL between the policy before and after it on the same states, and the update's losses,
    explained variance and gradient norms from the logger. A row a measurement goes to ``log_path/diagnostics.csv``.

    Measuring costs two policy forwards on ``n_states`` states a measurement and a copy of each step's observations;
    it draws no random number, so a run with it trains exactly as without it.

    :param diagnostics_freq: timesteps between measurements (at the first rollout end on or after each multiple)
    :param n_states: how many of the last visited states the policy is measured on
    :param log_path: the folder of ``diagnostics.csv`` (None: the rows are kept in ``rows`` only)
    :param verbose: Verbosity level: 0 for no output, 1 for a line a measurement
    """

    def __init__(self, diagnostics_freq: int = 10_000, n_states: int = 2048, log_path: str | None = None, verbose: int = 0):
        super().__init__(verbose)
        if not isinstance(diagnostics_freq, int) or diagnostics_freq < 1:
            raise ValueError(f"diagnostics_freq={diagnostics_freq!r} is invalid: expected an integer >= 1 (timesteps)")
        if not isinstance(n_states, int) or n_states < 1:
            raise ValueError(f"n_states={n_states!r} is invalid: expected an integer >= 1")
        self.diagnostics_freq = diagnostics_freq
        self.n_states = n_states
        self.log_path = log_path
        self.rows: list[dict[str, float]] = []
        self._states: np.ndarray | None = None  # a ring of the last visited states
        self._filled = 0
        self._position = 0
        self._next = 0  # the timestep of the next measurement
        self._pending: tuple[dict[str, float], th.Tensor, Any] | None = None  # (row so far, states, distribution before)

    def _init_callback(self) -> None:
        if not isinstance(self.model, OnPolicyAlgorithm) or not isinstance(self.model.policy, ActorCriticPolicy):
            raise TypeError(
                f"PolicyDiagnosticsCallback measures on-policy algorithms with an ActorCriticPolicy, got "
                f"{type(self.model).__name__} with {type(self.model.policy).__name__}"
            )
        self._next = max(self._next, self.model.num_timesteps)  # a restored callback keeps its schedule
        if self.log_path is not None:
            os.makedirs(self.log_path, exist_ok=True)

    def restore(self, path: str | os.PathLike) -> None:
        """
        Take back the rows of a ``diagnostics.csv`` (a resumed run's, of its checkpoint): later rows are appended to
        them, and the next measurement is at the next multiple of ``diagnostics_freq`` after the last row's.
        """
        with open(path, newline="") as file:
            self.rows = [{key: float(value) for key, value in row.items() if value != ""} for row in csv.DictReader(file)]
        if self.rows:
            self._next = (int(self.rows[-1]["timesteps"]) // self.diagnostics_freq + 1) * self.diagnostics_freq

    def _remember(self, observations: np.ndarray) -> None:
        if self._states is None:
            self._states = np.zeros((self.n_states, *observations.shape[1:]), dtype=observations.dtype)
        observations = observations[-self.n_states :]
        self._states[(self._position + np.arange(len(observations))) % self.n_states] = observations
        self._position = (self._position + len(observations)) % self.n_states
        self._filled = min(self._filled + len(observations), self.n_states)

    def _on_step(self) -> bool:
        # The states the policy acted in: the observations it was given (normalised where the env normalises)
        self._remember(np.asarray(self.model._last_obs))  # type: ignore[arg-type]
        return True

    def _distribution(self, states: th.Tensor) -> Any:
        with th.no_grad():
            return self.model.policy.get_distribution(states).distribution  # type: ignore[operator]

    def _on_rollout_end(self) -> None:
        if self.num_timesteps < self._next or self._states is None:
            return
        self._next = (self.num_timesteps // self.diagnostics_freq + 1) * self.diagnostics_freq
        states = obs_as_tensor(self._states[: self._filled], self.model.device)
        before = self._distribution(states)  # type: ignore[arg-type]
        row: dict[str, float] = {"timesteps": float(self.num_timesteps)}
        if isinstance(before, th.distributions.Normal):
            std, mean = before.stddev, before.mean
            row.update(std_mean=std.mean().item(), std_min=std.min().item(), std_max=std.max().item())
            row["mean_abs"] = mean.abs().mean().item()
            space = self.model.action_space
            low, high = th.as_tensor(space.low), th.as_tensor(space.high)  # type: ignore[attr-defined]
            row["out_of_bounds"] = ((mean < low) | (mean > high)).float().mean().item()
        entropy = before.entropy()
        row["entropy"] = (entropy.sum(-1) if entropy.ndim > 1 else entropy).mean().item()
        buffer = self.model.rollout_buffer  # type: ignore[attr-defined]
        filled = buffer.buffer_size if buffer.full else buffer.pos
        advantages, returns = buffer.advantages[:filled], buffer.returns[:filled]
        if advantages.size:
            row.update(advantage_mean_abs=float(np.abs(advantages).mean()), advantage_std=float(advantages.std()))
            row["return_std"] = float(returns.std())
        self._pending = (row, states, before)  # type: ignore[assignment]

    def _on_rollout_start(self) -> None:
        # Right after an update (SB3 calls train() between two rollouts): measure what it did
        self._complete()

    def _on_training_end(self) -> None:
        # learn() ends with an update (after its last rollout): measure that one too
        self._complete()

    def _complete(self) -> None:
        if self._pending is None:
            return
        row, states, before = self._pending
        self._pending = None
        after = self._distribution(states)
        kl = th.distributions.kl_divergence(before, after)
        row["kl"] = (kl.sum(-1) if kl.ndim > 1 else kl).mean().item()
        logged = self.model.logger.name_to_value
        for key in _TRAIN_KEYS:
            if f"train/{key}" in logged:
                row[key] = float(logged[f"train/{key}"])
        self.rows.append(row)
        if self.verbose >= 1:
            values = ", ".join(f"{key}={value:.4g}" for key, value in row.items() if key != "timesteps")
            print(f"Diagnostics at {int(row['timesteps'])}: {values}")
        if self.log_path is not None:
            self._write(row)

    def _write(self, row: dict[str, float]) -> None:
        path = os.path.join(self.log_path, "diagnostics.csv")  # type: ignore[arg-type]
        new = not os.path.exists(path) or len(self.rows) == 1
        with open(path, "w" if new else "a", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=COLUMNS, restval="")
            if new:
                writer.writeheader()
            writer.writerow(row)
