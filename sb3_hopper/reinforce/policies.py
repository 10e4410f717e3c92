from sb3_hopper.common.policies import PGActorCriticPolicy

# This file is here just to define MlpPolicy to work for Reinforce and GAEReinforce
MlpPolicy = PGActorCriticPolicy

__all__ = ["MlpPolicy"]
