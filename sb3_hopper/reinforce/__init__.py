from sb3_hopper.reinforce.policies import MlpPolicy
from sb3_hopper.reinforce.reinforce import GAEReinforce, Reinforce

__all__ = ["GAEReinforce", "MlpPolicy", "Reinforce"]
