"""sb3-hopper: the policy-gradient family of a MuJoCo Hopper course report, as Stable-Baselines3 algorithms."""

from sb3_hopper.common.pg_algorithm import NonFiniteLossError
from sb3_hopper.one_step_ac import OneStepActorCritic
from sb3_hopper.reinforce import GAEReinforce, Reinforce

__version__ = "0.1.0"

__all__ = ["GAEReinforce", "NonFiniteLossError", "OneStepActorCritic", "Reinforce", "__version__"]
