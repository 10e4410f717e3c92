from sb3_hopper.common.buffers import PGRolloutBuffer, PGRolloutBufferSamples
from sb3_hopper.common.pg_algorithm import NonFiniteLossError, PolicyGradientAlgorithm
from sb3_hopper.common.policies import PGActorCriticPolicy

__all__ = ["NonFiniteLossError", "PGActorCriticPolicy", "PGRolloutBuffer", "PGRolloutBufferSamples", "PolicyGradientAlgorithm"]
