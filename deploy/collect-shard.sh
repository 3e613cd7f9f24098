#!/usr/bin/env bash
# One shard of a collection spread over machines: `bbsea collect --shard INDEX/COUNT` into
# OUT/shard-INDEX. The Slurm array (slurm/collect-array.sbatch) and the Kubernetes indexed Job
# (kubernetes/collect-indexed-job.yaml) run it once per index; the shards' folders are then
# trained on together (`bbsea train --data OUT/shard-0 --data OUT/shard-1 ...`), which gives the
# same demonstrations, byte for byte, as one machine collecting the whole suite.
# Usage: deploy/collect-shard.sh INDEX COUNT OUT TASKS [more bbsea collect flags]
# Environment: BBSEA (the binary, default `bbsea` on PATH), RECIPE (default `table3`).
set -euo pipefail
[[ $# -ge 4 ]] || { echo "usage: $0 INDEX COUNT OUT TASKS [collect flags]" >&2; exit 2; }
index=$1 count=$2 out=$3 tasks=$4
shift 4
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
exec "${BBSEA:-bbsea}" collect --recipe "${RECIPE:-table3}" --tasks "$tasks" --shard "$index/$count" \
  --out "$out/shard-$index" "$@"
