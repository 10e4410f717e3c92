"""The report's SAC on both engines next to SB3's SAC with identical arguments, Hopper-v4, timed in alternation.

SB3's ``SAC``, ``ReportSAC`` (SB3 engine) and ``ReportSBXSAC`` (SBX engine, JAX) get the report's
arguments, with ``start_steps=learning_starts=500`` so that all three act at random and start updating
at the same step. Each is built and trained past its first update (for SBX: the compilation of its
update), which is timed apart as the first call's cost; then ``--repeats`` rounds of ``--steps`` timed
steps, the three in turns, so that a drifting machine hits them alike. Both engines use their own
default thread pools (all the machine's cores).

    python bench/sac_engines.py                # both engines on their own thread pools: bench/results/sac_engines.{json,md}
    python bench/sac_engines.py --threads 1    # one thread each: bench/results/sac_engines_threads1.{json,md}
"""

import argparse
import json
import os
import platform
import statistics
import time
import warnings
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.env_util import make_vec_env
from throughput import command_line

from sb3_hopper import ReportSAC
from sb3_hopper.sac import sac_class
from sb3_hopper.sac.preset import sb3_sac_arguments

# The report's SAC arguments, written once in the preset
SAC_ARGS: dict[str, Any] = {**sb3_sac_arguments(), "seed": 0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="timed steps per repeat (default: 500)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds (default: 3)")
    parser.add_argument("--threads", type=int, default=None, help="threads of both engines (default: their own pools)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results", help="output folder")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message=".*is out of date.*")
    if args.threads is not None:
        th.set_num_threads(args.threads)
        # Read by XLA when JAX starts (sac_class("sbx") imports it below)
        os.environ["XLA_FLAGS"] = f"--xla_cpu_multi_thread_eigen={'true' if args.threads > 1 else 'false'} " + (
            f"intra_op_parallelism_threads={args.threads}"
        )
    engines = [
        ("SB3 SAC (the report's arguments)", SAC, {}),
        ("ReportSAC (SB3 engine)", ReportSAC, {"start_steps": 500}),
        ("ReportSBXSAC (SBX engine, JAX)", sac_class("sbx"), {"start_steps": 500}),
    ]
    models, first_call = {}, {}
    for name, cls, extra in engines:
        model = cls("MlpPolicy", make_vec_env("Hopper-v4", seed=0), **SAC_ARGS, **extra)
        model.learn(500)  # random actions, no update
        start = time.perf_counter()
        model.learn(50, reset_num_timesteps=False)  # the first 50 gradient steps (SBX: compiled here)
        first_call[name] = time.perf_counter() - start
        model.learn(100, reset_num_timesteps=False)
        models[name] = model
    rates: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.repeats):
        for name, model in models.items():
            start_steps, start = model.num_timesteps, time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            rates[name].append((model.num_timesteps - start_steps) / (time.perf_counter() - start))
            print(f"{name}: {rates[name][-1]:.1f} steps/s", flush=True)
    base = statistics.median(rates["SB3 SAC (the report's arguments)"])
    rows = [
        {
            "name": name,
            "median_fps": statistics.median(values),
            "fps": values,
            "vs_sb3_sac": statistics.median(values) / base,
            "first_update_seconds": first_call[name],
        }
        for name, values in rates.items()
    ]
    import jax

    meta = {
        "command": command_line(),
        "cpu_count": os.cpu_count(),
        "torch_threads": th.get_num_threads(),
        "xla_flags": os.environ.get("XLA_FLAGS"),
        "platform": platform.platform(),
        "versions": {"torch": th.__version__, "jax": jax.__version__, "jax_devices": [str(d) for d in jax.devices()]},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "sac_engines" if args.threads is None else f"sac_engines_threads{args.threads}"
    (args.out / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = [
        "# The report's SAC on both engines, next to SB3's SAC with identical arguments, Hopper-v4",
        "",
        f"`{meta['command']}`: {args.repeats} rounds of {args.steps} timed steps in turns, after 650 steps "
        f"(updates from step 550); {meta['cpu_count']} CPUs, torch {th.__version__} ({meta['torch_threads']} threads), "
        f"JAX {jax.__version__} on {', '.join(meta['versions']['jax_devices'])}"
        + (f", XLA_FLAGS `{meta['xla_flags']}`." if meta["xla_flags"] else "."),
        "",
        "| run | steps/s (median) | each round | / SB3 SAC | first 50 gradient steps (s) |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        each = ", ".join(f"{value:.1f}" for value in row["fps"])
        first = f"{row['first_update_seconds']:.1f}"
        lines.append(f"| {row['name']} | {row['median_fps']:.1f} | {each} | {row['vs_sb3_sac']:.2f} | {first} |")
    (args.out / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print((args.out / f"{stem}.md").read_text())


if __name__ == "__main__":
    main()
