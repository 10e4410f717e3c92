"""The report's online one-step actor-critic (1 env, an update a step): each part's share of the time, then cProfile.

    python bench/profiles/online_update.py > bench/profiles/online_update.txt

Run once on the code of before the NumPy update (its commit's tree first on PYTHONPATH) for
``online_update_before.txt``. Paths in the profile are written relative to site-packages, the repository or
the standard library.
"""

import cProfile
import io
import pstats
import sys
import sysconfig
import time
import warnings
from pathlib import Path

import torch as th
from stable_baselines3.common.env_util import make_vec_env
from timers import timed  # bench/profiles/timers.py, beside this script

import sb3_hopper
from sb3_hopper import OneStepActorCritic

warnings.filterwarnings("ignore")
th.set_num_threads(1)
model = OneStepActorCritic("MlpPolicy", make_vec_env("Hopper-v4", n_envs=1, seed=0), online=True, seed=0, device="cpu")
model.learn(2000)
engine = getattr(model, "numpy_engine", lambda: None)()
print(f"update: {'NumPy (NumpyActorCriticUpdate)' if engine is not None else 'torch'}")
spent: dict[str, float] = {}
for owner, name in ((model, "train"), (model.env, "step"), (model.policy, "rollout_actions"), (model, "_rollout_values")):
    timed(owner, name, spent)
start, steps = time.perf_counter(), model.num_timesteps
model.learn(8192, reset_num_timesteps=False)
total, steps = time.perf_counter() - start, model.num_timesteps - steps
print(f"steps {steps} (an update each), {steps / total:.0f} steps/s, {total / steps * 1e6:.0f} us per step")
for name, seconds in spent.items():
    print(f"{name}: {seconds / total * 100:.1f}% of the time, {seconds / steps * 1e6:.0f} us per env step")
other = total - sum(spent.values())
print(f"other: {other / total * 100:.1f}% of the time, {other / steps * 1e6:.0f} us per env step")

profile = cProfile.Profile()
profile.runcall(model.learn, 4096, reset_num_timesteps=False)
out = io.StringIO()
pstats.Stats(profile, stream=out).sort_stats("tottime").print_stats(20)
text = out.getvalue()
roots = [sysconfig.get_paths()["purelib"], str(Path(sb3_hopper.__file__).parents[1]), sysconfig.get_paths()["stdlib"]]
for root in sorted(roots, key=len, reverse=True):
    text = text.replace(root.rstrip("/") + "/", "")
sys.stdout.write("\n".join(line.rstrip() for line in text.splitlines()[2:]) + "\n")
