"""First learning runs on Hopper-v4: each on-policy algorithm with its defaults (the report's settings).

Runs ``sb3-hopper train ALGO`` for the four rows, two at a time (one torch thread each), and writes
each run's ``result.json`` plus a table to ``docs/results/first_runs.md``.

    python bench/first_runs.py                      # 100k steps, seed 0
    python bench/first_runs.py --timesteps 20000    # a quicker look
"""

import argparse
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ALGOS = ["reinforce", "gae_reinforce", "one_step_ac", "one_step_ac_online"]
ROOT = Path(__file__).parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="Hopper-v4")
    parser.add_argument("--timesteps", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--models", type=Path, default=ROOT / "runs" / "first_runs", help="where the models go")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results")
    args = parser.parse_args()
    common = ["--env", args.env, "--timesteps", str(args.timesteps), "--seed", str(args.seed), "--threads", "1"]
    commands = [["sb3-hopper", "train", algo, *common, "--log-dir", str(args.models)] for algo in ALGOS]

    def run(command: list[str]) -> str:
        return subprocess.run(command, check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1]

    with ThreadPoolExecutor(args.workers) as pool:
        for line in pool.map(run, commands):
            print(line, flush=True)

    out = args.out / "first_runs"
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for algo in ALGOS:
        source = args.models / f"{algo}_{args.env}_seed{args.seed}" / "result.json"
        shutil.copy(source, out / f"{algo}.json")
        rows.append(json.loads(source.read_text()))
    lines = [
        f"# First runs on {args.env}",
        "",
        f"`python bench/first_runs.py {' '.join(sys.argv[1:])}`".replace(" `", "`"),
        "",
        f"Each algorithm with its defaults (the report's settings), one env, seed {args.seed}, "
        f"{args.timesteps} steps, two runs at a time on one torch thread each; final evaluation of the "
        "deterministic policy after training (not the best weights), on a separate env. The exact command of each run: "
        "`sb3-hopper train ALGO --env ... --timesteps ... --seed ... --threads 1` (its arguments are in the run's JSON).",
        "",
        "| algorithm | steps | updates | mean return | std | eval episodes | train time (s) | steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['algo']} | {row['timesteps']} | {row['updates']} | {row['mean_reward']:.1f} | {row['std_reward']:.1f} | "
            f"{row['eval_episodes']} | {row['train_seconds']} | {row['fps']} |"
        )
    (args.out / "first_runs.md").write_text("\n".join(lines) + "\n")
    print((args.out / "first_runs.md").read_text())


if __name__ == "__main__":
    main()
