"""The report's SAC preset, shared by the SB3 engine (``ReportSAC``) and the SBX engine (``ReportSBXSAC``)."""

import inspect
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_hopper.common.checks import check_auto_coefficient, check_count, check_range, check_schedule, shown
from sb3_hopper.common.extras import install_command
from sb3_hopper.common.pg_algorithm import NonFiniteLossError

# The report's fixed entropy temperature
FIXED_ALPHA = 0.3
# The report's actor and critic networks
NET_ARCH = (256, 256)

# The engines of the report's SAC: the name a model records, and the class that loads it
BACKENDS: dict[str, str] = {"sb3": "sb3_hopper.ReportSAC", "sbx": "sb3_hopper.sac.sbx_sac.ReportSBXSAC"}
JAX_INSTALL = install_command("jax")


def check_report_arguments(start_steps: Any, learning_starts: Any, ent_coef: Any, **arguments: Any) -> None:
    """Raise a ValueError naming the argument when one of the preset's arguments is invalid: what SB3's SAC takes and
    means (the learning rate of the on-policy classes' checks, gamma in (0, 1], tau in [0, 1] (0: a frozen target),
    counts >= 1, gradient_steps >= 0 (0: collect without training) or -1, ent_coef 'auto', 'auto_<initial value>' or a
    positive float)."""
    check_schedule("learning_rate", arguments["learning_rate"])
    check_range("gamma", arguments["gamma"], 0.0, 1.0, low_open=True)
    check_range("tau", arguments["tau"], 0.0, 1.0, low_open=False)
    for name in ("buffer_size", "batch_size"):
        check_count(name, arguments[name])
    gradient_steps = arguments["gradient_steps"]
    # SB3 reads any negative count as -1; the preset takes -1 only, the one SB3 documents
    if not (isinstance(gradient_steps, (int, np.integer)) and not isinstance(gradient_steps, bool) and
            (gradient_steps >= 0 or gradient_steps == -1)):  # fmt: skip
        raise ValueError(
            f"gradient_steps={shown(gradient_steps)} is invalid: expected an integer >= 0 (0: collect without training), "
            "or -1 (as many as steps)"
        )
    if not (isinstance(start_steps, (int, np.integer)) and not isinstance(start_steps, bool) and start_steps >= 0):
        raise ValueError(f"start_steps={shown(start_steps)} is invalid: expected an integer >= 0")
    if not (isinstance(learning_starts, (int, np.integer)) and learning_starts >= 0):
        raise ValueError(f"learning_starts={shown(learning_starts)} is invalid: expected an integer >= 0")
    check_auto_coefficient("ent_coef", ent_coef)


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


F = TypeVar("F", bound=Callable[..., Any])


def with_weight_init(default: str) -> Callable[[F], F]:
    """
    A decorator of an engine class's ``__init__(self, policy, env, *args, weight_init=default, **kwargs)``: it gets the
    signature it passes its arguments on under, :class:`ReportPreset`'s with ``weight_init`` keyword-only, so that
    ``inspect.signature`` and ``help()`` show the preset's defaults, not ``*args``.
    """

    def decorate(init: F) -> F:
        parameters = list(inspect.signature(ReportPreset.__init__).parameters.values())
        keyword = inspect.Parameter("weight_init", inspect.Parameter.KEYWORD_ONLY, default=default, annotation=str)
        init.__signature__ = inspect.Signature([*parameters[:-1], keyword, parameters[-1]])  # type: ignore[attr-defined]
        return init

    return decorate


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
    num_timesteps: int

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
        check_report_arguments(
            start_steps, learning_starts, ent_coef, learning_rate=learning_rate, gamma=gamma, tau=tau,
            buffer_size=buffer_size, batch_size=batch_size, gradient_steps=gradient_steps,
        )  # fmt: skip
        self.start_steps = int(start_steps)
        self.backend = self.BACKEND
        policy_kwargs = {"net_arch": list(NET_ARCH), **(policy_kwargs or {})}
        try:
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
                # A whole number as a float: SBX asserts a float (YAML's `ent_coef: 1` is an int), SB3 converts it
                ent_coef=ent_coef if isinstance(ent_coef, str) else float(ent_coef),
                target_entropy=target_entropy,
                policy_kwargs=policy_kwargs,
                _init_setup_model=_init_setup_model,
                **kwargs,
            )
        except AssertionError as error:  # SB3's check of the action space: a sentence, not an assert
            if "action spaces" not in str(error):
                raise
            raise ValueError(
                f"action space {getattr(self, 'action_space', None)} is not supported by {type(self).__name__}: "
                "accepted is a Box"
            ) from None

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """
        The engine's update, then a check of the networks: where a parameter became NaN or infinite, the parameters
        of before the update are put back and ``NonFiniteLossError`` stops training (so no model with non-finite
        weights is saved).

        :param gradient_steps: gradient steps of this update
        :param batch_size: minibatch size of each step
        """
        snapshot = self._snapshot()
        super().train(gradient_steps, batch_size)  # type: ignore[misc]
        if not self._finite():
            self._restore(snapshot)
            raise NonFiniteLossError(
                f"the SAC networks became non-finite in the update at timestep {self.num_timesteps}: training "
                "stopped, the parameters of before that update are kept"
            )

    def _snapshot(self) -> Any:
        """The parameters to put back if an update makes them non-finite (the engine's own)."""
        raise NotImplementedError

    def _restore(self, snapshot: Any) -> None:
        """Put back the parameters of ``_snapshot``."""
        raise NotImplementedError

    def _finite(self) -> bool:
        """Whether every parameter (actor, critics, targets, entropy coefficient) is finite."""
        raise NotImplementedError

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
