from sb3_hopper.common.policies import PGActorCriticCnnPolicy, PGActorCriticPolicy, PGMultiInputActorCriticPolicy

# This file is here just to define the policy aliases of Reinforce and GAEReinforce (SB3's three)
MlpPolicy = PGActorCriticPolicy
CnnPolicy = PGActorCriticCnnPolicy
MultiInputPolicy = PGMultiInputActorCriticPolicy

__all__ = ["CnnPolicy", "MlpPolicy", "MultiInputPolicy"]
