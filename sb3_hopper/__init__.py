"""sb3-hopper: the policy-gradient family of a MuJoCo Hopper course report, as Stable-Baselines3 algorithms."""

from sb3_hopper.common.pg_algorithm import NonFiniteLossError
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce
from sb3_hopper.sac import FIXED_ALPHA, ReportSAC

__version__ = "0.1.0"

__all__ = ["FIXED_ALPHA", "GAEReinforce", "NonFiniteLossError", "OneStepActorCritic", "Reinforce", "ReportSAC", "__version__"]
