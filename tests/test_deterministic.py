"""Same seed, same result; another seed, another result."""

import pytest
import torch as th
from algos import CONFIGS
from envs import TargetEnv


def train(cls, kwargs, seed):
    model = cls("MlpPolicy", TargetEnv(), seed=seed, n_critic_updates=2, **kwargs)
    model.learn(300)
    return model


@pytest.mark.parametrize("config", CONFIGS)
def test_same_seed_same_parameters(config):
    cls, kwargs = CONFIGS[config]
    first, second = train(cls, kwargs, 3), train(cls, kwargs, 3)
    assert first._n_updates == second._n_updates >= 2
    for (name, a), b in zip(first.policy.state_dict().items(), second.policy.state_dict().values(), strict=True):
        assert th.equal(a, b), name
    other = train(cls, kwargs, 4)
    assert not all(
        th.equal(a, b) for a, b in zip(first.policy.state_dict().values(), other.policy.state_dict().values(), strict=True)
    )
