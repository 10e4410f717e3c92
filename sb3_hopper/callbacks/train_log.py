"""A callback that keeps, every so many steps, the training values the model's logger holds (SAC's alpha and losses)."""

import csv
import os
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

# Timesteps between the rows of a run's train_log.csv (sb3_hopper.run gives every off-policy run one)
TRAIN_LOG_FREQ = 1000


class TrainLogCallback(BaseCallback):
    """
    Every ``log_freq`` timesteps, a row of the values the model's logger holds under ``prefix`` (SB3's and SBX's SAC
    record ``train/ent_coef``, the entropy coefficient alpha, ``train/actor_loss``, ``train/critic_loss`` and, with
    an auto-tuned alpha, ``train/ent_coef_loss`` at each update), into ``rows`` and ``log_path/train_log.csv``.

    Rows are taken at the start of a rollout, right after an update (the logger's values are then the last update's,
    means over its gradient steps; before the first update there is nothing to take). It reads the logger only: the
    run trains the same with it. The columns are ``timesteps`` and the keys of the first row, without the prefix.

    :param log_freq: timesteps between rows (at the first rollout start on or after each multiple)
    :param log_path: the folder of ``train_log.csv`` (None: the rows are kept in ``rows`` only)
    :param prefix: the logger keys taken
    """

    def __init__(self, log_freq: int = TRAIN_LOG_FREQ, log_path: str | None = None, prefix: str = "train/"):
        super().__init__()
        if not isinstance(log_freq, int) or log_freq < 1:
            raise ValueError(f"log_freq={log_freq!r} is invalid: expected an integer >= 1 (timesteps)")
        self.log_freq = log_freq
        self.log_path = log_path
        self.prefix = prefix
        self.rows: list[dict[str, Any]] = []
        self._next = 0

    @property
    def path(self) -> str | None:
        """The CSV file, or None without ``log_path``."""
        return None if self.log_path is None else os.path.join(self.log_path, "train_log.csv")

    def _init_callback(self) -> None:
        self._next = max(self._next, self.model.num_timesteps)

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self._next:
            self._take()

    def _on_training_end(self) -> None:
        if not self.rows or self.rows[-1]["timesteps"] < self.num_timesteps:
            self._take()

    def _take(self) -> None:
        values = {
            key[len(self.prefix) :]: float(value)
            for key, value in self.model.logger.name_to_value.items()
            if key.startswith(self.prefix) and isinstance(value, (int, float))
        }
        if not values:
            return
        self._next = (self.num_timesteps // self.log_freq + 1) * self.log_freq
        row = {"timesteps": int(self.num_timesteps), **values}
        self.rows.append(row)
        path = self.path
        if path is None:
            return
        os.makedirs(self.log_path, exist_ok=True)  # type: ignore[arg-type]
        if os.path.exists(path):
            with open(path, newline="") as file:
                columns = next(csv.reader(file), None)
        else:
            columns = None
        with open(path, "a" if columns else "w", newline="") as file:
            writer = csv.DictWriter(file, fieldnames=columns or list(row), restval="", extrasaction="ignore")
            if not columns:
                writer.writeheader()
            writer.writerow(row)

    def restore(self, path: str | os.PathLike) -> None:
        """Take back the rows of a ``train_log.csv`` (a resumed run's, of its checkpoint): later rows follow them."""
        with open(path, newline="") as file:
            self.rows = [
                {key: (int(value) if key == "timesteps" else float(value)) for key, value in row.items() if value != ""}
                for row in csv.DictReader(file)
            ]
        if self.rows:
            self._next = (self.rows[-1]["timesteps"] // self.log_freq + 1) * self.log_freq
