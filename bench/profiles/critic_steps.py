"""The report's critic update alone: 80 full-batch steps on 2048 samples; ms a rollout and us per env step.

python bench/profiles/critic_steps.py THREADS
"""

import sys
import time
import warnings

import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_hopper import GAEReinforce

warnings.filterwarnings("ignore")
threads = int(sys.argv[1])
th.set_num_threads(threads)
model = GAEReinforce("MlpPolicy", make_vec_env("Hopper-v4", n_envs=8, seed=0), n_steps=256, seed=0, device="cpu")
obs, returns = th.randn(2048, 11), th.randn(2048)
seconds = 0.0
for _ in range(3):  # the last of three repeats
    start = time.perf_counter()
    model.fit_critic(obs, returns)  # the report's n_critic_updates=80, as train() runs them
    seconds = time.perf_counter() - start
print(f"{threads} threads: {seconds * 1e3:.1f} ms per 80 steps, {seconds / 2048 * 1e6:.1f} us per env step")
