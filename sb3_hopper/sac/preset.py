"""The report's SAC preset, shared by the SB3 engine (``ReportSAC``) and the SBX engine (``ReportSBXSAC``)."""

import inspect
import json
import zipfile
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hopper.common.extras import install_command

# The report's fixed entropy temperature
FIXED_ALPHA = 0.3
# The report's actor and critic networks
NET_ARCH = (256, 256)

# The engines of the report's SAC: the name a model records, and the class that loads it
BACKENDS: dict[str, str] = {"sb3": "sb3_hopper.ReportSAC", "sbx": "sb3_hopper.sac.sbx_sac.ReportSBXSAC"}
JAX_INSTALL = install_command("jax")


def check_report_arguments(start_steps: Any, learning_starts: Any, ent_coef: Any) -> None:
    """Raise a ValueError naming the argument when one of the preset's own arguments is invalid."""
    if not (isinstance(start_steps, (int, np.integer)) and not isinstance(start_steps, bool) and start_steps >= 0):
        raise ValueError(f"start_steps={start_steps!r} is invalid: expected an integer >= 0")
    if not (isinstance(learning_starts, (int, np.integer)) and learning_starts >= 0):
        raise ValueError(f"learning_starts={learning_starts!r} is invalid: expected an integer >= 0")
    if isinstance(ent_coef, str) and not ent_coef.startswith("auto"):
        raise ValueError(f"ent_coef={ent_coef!r} is invalid: expected 'auto', 'auto_<initial value>' or a positive float")
    if not isinstance(ent_coef, str) and not ent_coef > 0:
        raise ValueError(f"ent_coef={ent_coef!r} is invalid: expected 'auto', 'auto_<initial value>' or a positive float")


def saved_backend(path: Any) -> str | None:
    """
    The engine that trained a saved model (``"sb3"`` or ``"sbx"``), read from its zip without unpickling
    anything; None when ``path`` is not a file name or the file says nothing.
    """
    if not isinstance(path, (str, Path)):
        return None
    path = Path(path)
    if not path.is_file() and path.with_suffix(".zip").is_file():
        path = path.with_suffix(".zip")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None  # SB3's own load says what is wrong with the file
    if isinstance(data.get("backend"), str):
        return data["backend"]
    policy_class = data.get("policy_class")
    if isinstance(policy_class, dict) and isinstance(policy_class.get("__module__"), str):
        return "sbx" if policy_class["__module__"].startswith("sbx") else "sb3"
    return None


def sb3_sac_arguments() -> dict[str, Any]:
    """
    The preset's arguments as SB3's own ``SAC`` takes them (the defaults of :class:`ReportPreset`, the one place they
    are written): SB3's SAC cannot split the random-action phase from the first update, so ``start_steps`` is left
    out and ``learning_starts`` ends both; give the preset ``start_steps=learning_starts`` to compare the two.
    """
    parameters = inspect.signature(ReportPreset.__init__).parameters
    names = ("learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
             "gradient_steps", "ent_coef", "target_entropy")  # fmt: skip
    return {**{name: parameters[name].default for name in names}, "policy_kwargs": {"net_arch": list(NET_ARCH)}}


class ReportPreset:
    """
    The report's SAC arguments as defaults, and the split of the random-action phase
    (``start_steps``) from the first update (``learning_starts``), on top of an SB3-API SAC class.
    ``BACKEND`` names the engine; a model records it (``model.backend``), and ``load`` refuses a
    model trained by the other engine with a message naming the class that loads it.
    """

    BACKEND: ClassVar[str]
    start_steps: int
    backend: str

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        buffer_size: int = 1_000_000,
        start_steps: int = 1000,
        learning_starts: int = 500,
        batch_size: int = 512,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 50,
        gradient_steps: int = 50,
        ent_coef: str | float = "auto",
        target_entropy: str | float = "auto",
        policy_kwargs: dict[str, Any] | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        check_report_arguments(start_steps, learning_starts, ent_coef)
        self.start_steps = int(start_steps)
        self.backend = self.BACKEND
        policy_kwargs = {"net_arch": list(NET_ARCH), **(policy_kwargs or {})}
        super().__init__(  # type: ignore[call-arg]
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=int(learning_starts),
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            ent_coef=ent_coef,
            target_entropy=target_entropy,
            policy_kwargs=policy_kwargs,
            _init_setup_model=_init_setup_model,
            **kwargs,
        )

    def _sample_action(
        self,
        learning_starts: int,
        action_noise: ActionNoise | None = None,
        n_envs: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        # SB3 passes learning_starts as the end of the random-action phase: use start_steps instead
        return super()._sample_action(self.start_steps, action_noise, n_envs)  # type: ignore[misc]

    @classmethod
    def load(cls, path: Any, *args: Any, **kwargs: Any) -> Any:  # type: ignore[override]
        """
        SB3's ``load``, after checking that this engine trained the model (``model.backend``).

        :param path: path to the file (or a file-like) where to load the agent from
        :param args: SB3's ``load`` arguments (``env``, ``device``, ...)
        :param kwargs: SB3's ``load`` keyword arguments
        :return: new model instance with loaded parameters
        """
        backend = saved_backend(path)
        if backend is not None and backend != cls.BACKEND:
            hint = f" ({JAX_INSTALL})" if backend == "sbx" else ""
            raise ValueError(
                f"{str(path)!r} was trained by the {backend!r} engine, not {cls.BACKEND!r}: "
                f"load it with {BACKENDS.get(backend, backend)}.load{hint}"
            )
        return super().load(path, *args, **kwargs)  # type: ignore[misc]
