#!/bin/bash
# The README's first command as a new user runs it, timed, and the GIF of its run (issue 28). From the root of a
# fresh clone, in a fresh venv where the README's install has been done (pip install torch==2.13.0 && pip install .):
#
#     bash bench/first_command.sh
#
# writes docs/results/first_command/: train.log (the command's output, with its wall-clock time), result.json (the
# run's), hopper.gif and record.log (`sb3-hopper record` of the run's best weights). The run itself is in logs/.
set -euo pipefail
OUT=docs/results/first_command
RUN=logs/gae_reinforce_tuned_Hopper-v4_seed0
if [ -e "$RUN" ]; then
    echo "$RUN exists: run this from a fresh clone (train would write the run to another folder)" >&2
    exit 2
fi
mkdir -p "$OUT"
start=$(date +%s)
sb3-hopper train gae_reinforce_tuned --env Hopper-v4 > "$OUT/train.log" 2>&1
echo "wall-clock time of the command: $(( $(date +%s) - start )) s" >> "$OUT/train.log"
cp "$RUN/result.json" "$OUT/result.json"
sb3-hopper record "$RUN" --seconds 2 --out "$OUT/hopper.gif" --force > "$OUT/record.log" 2>&1
cat "$OUT/record.log"
tail -n 2 "$OUT/train.log"
