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
    parser.add_argument(
        "--models", type=Path, default=Path("runs") / "first_runs", help="where the runs go (from the repo root)"
    )
    parser.add_argument("--out", type=Path, default=Path("docs") / "results", help="results folder (from the repo root)")
    args = parser.parse_args()
    common = ["--env", args.env, "--timesteps", str(args.timesteps), "--seed", str(args.seed)]
    common += ["--threads", "1", "--verbose", "0", "--eval-freq", "0"]
    commands = [["sb3-hopper", "train", algo, *common, "--log-dir", str(args.models)] for algo in ALGOS]

    def run(command: list[str]) -> str:
        return subprocess.run(command, check=True, capture_output=True, text=True, cwd=ROOT).stdout.strip().splitlines()[-1]

    with ThreadPoolExecutor(args.workers) as pool:
        lines_out = list(pool.map(run, commands))
    print("\n".join(lines_out), flush=True)

    out = ROOT / args.out / "first_runs"
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for line in lines_out:
        run_dir = ROOT / line.rsplit("run saved in ", 1)[1]
        row = json.loads((run_dir / "result.json").read_text())
        shutil.copy(run_dir / "config.yml", out / f"{row['algo']}.config.yml")
        (out / f"{row['algo']}.json").write_text(json.dumps(row, indent=2) + "\n")
        rows.append(row)
    lines = [
        f"# First runs on {args.env}",
        "",
        f"`python bench/first_runs.py {' '.join(sys.argv[1:])}`".replace(" `", "`"),
        "",
        f"Each algorithm with its defaults (the report's settings), one env, seed {args.seed}, "
        f"{args.timesteps} steps, two runs at a time on one torch thread each; final evaluation of the "
        "deterministic policy after training (no periodic evaluation, no best weights), on a separate env. Each run: "
        f"`sb3-hopper train ALGO {' '.join(common)}`; each run's hyperparameters are in `first_runs/ALGO.config.yml`.",
        "",
        "| algorithm | steps | updates | mean return | std | eval episodes | train time (s) | steps/s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['algo']} | {row['timesteps']} | {row['updates']} | {row['mean_reward']:.1f} | {row['std_reward']:.1f} | "
            f"{row['eval_episodes']} | {row['train_seconds']} | {row['fps']} |"
        )
    (ROOT / args.out / "first_runs.md").write_text("\n".join(lines) + "\n")
    print((ROOT / args.out / "first_runs.md").read_text())


if __name__ == "__main__":
    main()
