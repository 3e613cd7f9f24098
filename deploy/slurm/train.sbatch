#!/usr/bin/env bash
# Trains Table 3's recipe on the merged shard folders of collect-array.sbatch (on a GPU node
# when one is given: `--device auto` uses CUDA when the libtorch it was built with has it).
#SBATCH --job-name=bbsea-train
#SBATCH --cpus-per-task=4
#SBATCH --mem=16G
#SBATCH --time=04:00:00
set -euo pipefail
OUT=${OUT:-$PWD/bbsea-shards}
export OMP_WAIT_POLICY=PASSIVE
data=()
for d in "$OUT"/shard-*; do data+=(--data "$d"); done
bbsea train --recipe table3 "${data[@]}" --out "$OUT/policy" --select suites/table3.json --device auto
