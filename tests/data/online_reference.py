"""
The reference of ``tests/test_numpy_update.py``: OneStepActorCritic online on Pendulum-v1, trained by torch's update.

Made by the code before the NumPy update existed (commit 1eaac8c), so that the test compares the new path
with what the package learned before it:

    git worktree add WORKTREE 1eaac8c
    PYTHONPATH=WORKTREE python tests/data/online_reference.py tests/data/online_reference.npz

With the NumPy update in the tree, ``model.numpy_update = False`` gives torch's update, which the test also checks.
"""

import sys
import warnings

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize
from torch import nn

from sb3_hopper import OneStepActorCritic

# name: (n_envs, VecNormalize, steps, algorithm's keyword arguments); 1 env is the report's online setting,
# 4 envs with VecNormalize and clipping are the tuned online entry's, the others cover the update's options
CASES = {
    "report": (1, False, 3000, {}),
    "tuned": (4, True, 3000, {"max_grad_norm": 0.5}),
    "options": (
        2,
        False,
        2000,
        {
            "ent_coef": 0.01,
            "n_critic_updates": 3,
            "normalize_advantage": True,
            "discounted_policy_gradient": True,
            "policy_kwargs": {"squash_mean": True, "net_arch": [32, 32]},
        },
    ),
    "independent_std_relu": (
        1,
        False,
        1000,
        {"policy_kwargs": {"state_dependent_std": False, "log_std_init": -0.5, "activation_fn": nn.ReLU}},
    ),
}


def train(name: str, numpy_update: bool | None = None) -> OneStepActorCritic:
    """A model of ``CASES[name]`` trained from seed 0 (``numpy_update``: the path, where the tree has the choice)."""
    n_envs, normalize, steps, kwargs = CASES[name]
    env = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)
    if normalize:
        env = VecNormalize(env)
    model = OneStepActorCritic("MlpPolicy", env, online=True, seed=0, device="cpu", **kwargs)
    if numpy_update is not None:
        model.numpy_update = numpy_update
    model.learn(steps)
    return model


def arrays(model: OneStepActorCritic, name: str) -> dict[str, np.ndarray]:
    """The policy's parameters and the critic optimizer's first moment, keyed ``CASE/NAME``."""
    out = {f"{name}/{key}": value.numpy().copy() for key, value in model.policy.state_dict().items()}
    moments = [model.critic_optimizer.state[p]["exp_avg"] for p in model.critic_optimizer.param_groups[0]["params"]]
    out[f"{name}/critic_exp_avg"] = th.cat([moment.reshape(-1) for moment in moments]).numpy().copy()
    return out


if __name__ == "__main__":
    warnings.filterwarnings("ignore")
    th.set_num_threads(1)
    result: dict[str, np.ndarray] = {}
    for case in CASES:
        result.update(arrays(train(case), case))
    np.savez_compressed(sys.argv[1], **result)
