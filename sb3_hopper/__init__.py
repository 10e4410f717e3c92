"""sb3-hopper: the policy-gradient family of a MuJoCo Hopper course report, as Stable-Baselines3 algorithms."""

from sb3_hopper.callbacks import AUCEvalCallback
from sb3_hopper.common.pg_algorithm import NonFiniteLossError
from sb3_hopper.common.vec_env import make_vec_env
from sb3_hopper.configs import load_entry
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce
from sb3_hopper.sac import FIXED_ALPHA, ReportSAC, sac_class

__version__ = "0.1.0"  # the one place of the version: pyproject.toml reads it ([tool.setuptools.dynamic])

__all__ = [
    "FIXED_ALPHA",
    "AUCEvalCallback",
    "GAEReinforce",
    "NonFiniteLossError",
    "OneStepActorCritic",
    "Reinforce",
    "ReportSAC",
    "__version__",
    "load_entry",
    "make_vec_env",
    "sac_class",
]
