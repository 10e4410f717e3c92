"""The report's episode mode (Reinforce, 1 env): each part's share of the time (per-call timers), then cProfile."""

import cProfile
import pstats
import time
import warnings

from stable_baselines3.common.env_util import make_vec_env
from timers import timed  # bench/profiles/timers.py, beside this script

from sb3_hopper import Reinforce

warnings.filterwarnings("ignore")
model = Reinforce("MlpPolicy", make_vec_env("Hopper-v4", n_envs=1, seed=0), seed=0, device="cpu")
model.learn(2000)
spent: dict[str, float] = {}
for owner, name in ((model, "train"), (model.env, "step"), (model.policy, "rollout_actions"), (model, "_rollout_values")):
    timed(owner, name, spent)
start, steps, updates = time.perf_counter(), model.num_timesteps, model._n_updates
model.learn(8192, reset_num_timesteps=False)
total, steps, updates = time.perf_counter() - start, model.num_timesteps - steps, model._n_updates - updates
print(f"steps {steps}, episodes (updates) {updates}, mean episode {steps / updates:.1f} steps, {steps / total:.0f} steps/s")
for name, seconds in spent.items():
    print(f"{name}: {seconds / total * 100:.1f}% of the time, {seconds / steps * 1e6:.0f} us per env step")
print(f"other: {(total - sum(spent.values())) / total * 100:.1f}%")
cProfile.run("model.learn(8192, reset_num_timesteps=False)", "episode_mode.prof")
pstats.Stats("episode_mode.prof").sort_stats("tottime").print_stats(15)
