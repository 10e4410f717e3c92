"""Does PyTorch's initialisation close the SBX engine's gap to SB3 on Hopper? The three variants of the report's SAC
(auto alpha) side by side, from their ``reproduce`` folders, with an exact permutation test of each difference.

    python bench/sbx_init.py    # writes docs/results/sbx_init.md

The folders (docs/sac_engines.md gives their commands): ``sbx_init_100k/flax`` (SBX, Flax's initialisation, the
preset's default), ``sbx_init_100k/torch`` (SBX, ``weight_init="torch"``) and ``report_sac_100k`` (SB3: the SAC
rows of the report's table, the same protocol). The variants must share their protocol (steps, evaluation,
final episodes, evaluation envs): a comparison of unlike runs is refused.
"""

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

from sb3_hopper.experiments.report import AUC_UNIT, iqm_ci, load_runs

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
# (label, folder, row of its runs)
VARIANTS = (
    ("SBX, Flax's initialisation (lecun_normal, zero biases)", "sbx_init_100k/flax", "sac_auto_sbx"),
    ("SBX, PyTorch's initialisation (weight_init='torch')", "sbx_init_100k/torch", "sac_auto_sbx"),
    ("SB3 (PyTorch)", "report_sac_100k", "sac_auto"),
)
# The protocol fields two variants must share
SHARED = ("env_id", "timesteps", "eval_freq", "eval_episodes", "final_episodes", "eval_envs")
# (result key, column title, scale, decimals)
METRICS = (
    ("performance", "performance (best weights)", 1.0, 0),
    ("final", "final (mean of the last 3 evaluations)", 1.0, 0),
    ("auc", "AUC, return x steps / 1e6", 1 / AUC_UNIT, 1),
)


def permutation_p(first: list[float], second: list[float]) -> float:
    """Two-sided exact permutation test of the difference of means (SciPy's, over every split of the pooled values)."""
    from scipy import stats

    result = stats.permutation_test(
        (first, second), lambda a, b: np.mean(a) - np.mean(b), permutation_type="independent", n_resamples=np.inf
    )
    return float(result.pvalue)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=RESULTS, help="the folder of the results folders")
    parser.add_argument("--out", type=Path, default=RESULTS / "sbx_init.md")
    args = parser.parse_args(argv)

    found = []
    protocols = {}
    missing = []
    for label, folder, row in VARIANTS:
        path = args.results / folder
        runs = [run for run in load_runs(path) if run["row"] == row] if (path / "runs").is_dir() else []
        if runs:
            protocol = json.loads((path / "protocol.json").read_text())
            protocols[folder] = {key: protocol.get(key) for key in SHARED}
            found.append((label, folder, sorted(runs, key=lambda run: run["seed"])))
        else:
            missing.append((label, folder))
    if len({json.dumps(protocol, sort_keys=True) for protocol in protocols.values()}) > 1:
        shown = "; ".join(f"{folder}: {protocol}" for folder, protocol in protocols.items())
        print(f"the variants were run under different protocols, not compared: {shown}", file=sys.stderr)
        return 2
    if not found:
        print("no runs of any variant yet", file=sys.stderr)
        return 2

    protocol = next(iter(protocols.values()))
    lines = [
        "# The SBX engine's initialisation: SAC (auto alpha) on Hopper-v4, three variants",
        "",
        f"`python bench/sbx_init.py`. Protocol: {protocol['timesteps']} steps a run; {protocol['eval_episodes']} "
        f"deterministic episodes every {protocol['eval_freq']} steps; performance = the best weights over "
        f"{protocol['final_episodes']} episodes. Mean ± std over seeds, IQM [95% CI] of the performance.",
        "",
        "| variant | folder | seeds | performance | performance IQM [95% CI] | final | AUC (return x steps / 1e6) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, folder, runs in found:
        cells = []
        for key, _, scale, digits in METRICS:
            values = [run[key] * scale for run in runs]
            cells.append(f"{np.mean(values):.{digits}f} ± {np.std(values):.{digits}f}")
        iqm, low, high = iqm_ci([run["performance"] for run in runs])
        seeds = " ".join(str(run["seed"]) for run in runs)
        lines.append(f"| {label} | `{folder}` | {seeds} | {cells[0]} | {iqm:.0f} [{low:.0f}, {high:.0f}] | "
                     f"{cells[1]} | {cells[2]} |")  # fmt: skip
    lines += [f"| {label} | `{folder}` | not run yet | | | | |" for label, folder in missing]
    lines += ["", "Differences of the means, with the two-sided exact permutation test's p:", ""]
    lines += ["| comparison | " + " | ".join(title for _, title, _, _ in METRICS) + " |", "|---|---|---|---|"]
    for (first, _, one), (second, _, two) in itertools.combinations(found, 2):
        cells = []
        for key, _, scale, digits in METRICS:
            a, b = [run[key] * scale for run in two], [run[key] * scale for run in one]
            cells.append(f"{np.mean(a) - np.mean(b):+.{digits}f} (p = {permutation_p(a, b):.2f})")
        lines.append(f"| {second} - {first} | " + " | ".join(cells) + " |")
    lines += ["", "Library versions of each variant's runs (result.json `versions`):", ""]
    for label, _, runs in found:
        seen = sorted({json.dumps(run.get("versions") or {}, sort_keys=True) for run in runs})
        listed = [", ".join(f"{name} {version}" for name, version in json.loads(text).items()) for text in seen]
        lines.append(f"- {label}: " + "; ".join(text or "not recorded" for text in listed))
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
