from sb3_hopper.common.buffers import PGDictRolloutBuffer, PGRolloutBuffer, PGRolloutBufferSamples
from sb3_hopper.common.pg_algorithm import NonFiniteLossError, PolicyGradientAlgorithm
from sb3_hopper.common.policies import PGActorCriticCnnPolicy, PGActorCriticPolicy, PGMultiInputActorCriticPolicy

__all__ = [
    "NonFiniteLossError",
    "PGActorCriticCnnPolicy",
    "PGActorCriticPolicy",
    "PGDictRolloutBuffer",
    "PGMultiInputActorCriticPolicy",
    "PGRolloutBuffer",
    "PGRolloutBufferSamples",
    "PolicyGradientAlgorithm",
]
