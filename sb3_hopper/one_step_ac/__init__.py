from sb3_hopper.one_step_ac.one_step_ac import OneStepActorCritic
from sb3_hopper.one_step_ac.policies import CnnPolicy, MlpPolicy, MultiInputPolicy

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy", "OneStepActorCritic"]
