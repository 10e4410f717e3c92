from sb3_hopper.one_step_ac.one_step_ac import OneStepActorCritic
from sb3_hopper.one_step_ac.policies import MlpPolicy

__all__ = ["MlpPolicy", "OneStepActorCritic"]
