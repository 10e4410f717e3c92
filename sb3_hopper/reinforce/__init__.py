from sb3_hopper.reinforce.policies import CnnPolicy, MlpPolicy, MultiInputPolicy
from sb3_hopper.reinforce.reinforce import GAEReinforce, Reinforce

__all__ = ["CnnPolicy", "GAEReinforce", "MlpPolicy", "MultiInputPolicy", "Reinforce"]
