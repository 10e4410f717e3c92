"""The rollout's actor pass per env.step (8 envs), tight and between MuJoCo steps: distribution path vs NumPy actor."""

import time
import warnings

import numpy as np
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_hopper import GAEReinforce

warnings.filterwarnings("ignore")
th.set_num_threads(1)
env = make_vec_env("Hopper-v4", n_envs=8, seed=0)
policy = GAEReinforce("MlpPolicy", env, n_steps=256, seed=0, device="cpu").policy
obs, zero = env.reset(), np.zeros((8, 3))
for fast in (False, True):
    policy.fast_rollout = fast
    for _ in range(300):
        policy.rollout_actions(obs)
    start = time.perf_counter()
    for _ in range(2000):
        policy.rollout_actions(obs)
    tight = (time.perf_counter() - start) / 2000 * 1e6
    spent = 0.0
    for _ in range(2000):
        env.step(zero)
        start = time.perf_counter()
        policy.rollout_actions(obs)
        spent += time.perf_counter() - start
    print(f"{'NumPy actor' if fast else 'distribution path'}: {tight:.0f} us tight, {spent / 2000 * 1e6:.0f} us interleaved")
