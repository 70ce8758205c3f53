#!/usr/bin/env bash
# The launch recipes of docs/CLUSTER.md, as far as one machine can run them:
# the Slurm script parses, and its srun line's options, spelt for mpiexec
# (ranks per node, cores per rank, bound), run a render whose run.json says
# how many ranks shared the node and how many threads ran tasks.
#   cluster_recipes.sh CINESCHED_EXE SCRATCH_DIR MPIEXEC...
set -euo pipefail
exe=$1 scratch=$2
shift 2
root="$(cd "$(dirname "$0")/.." && pwd)"
bash -n "$root/tools/cluster/cinesched.sbatch"
grep -q -- "--cpus-per-task" "$root/tools/cluster/cinesched.sbatch"
rm -rf "$scratch" && mkdir -p "$scratch"
# srun --ntasks-per-node=2 --cpus-per-task=1 --cpu-bind=cores, as mpiexec:
"$@" -n 2 --map-by ppr:2:node:pe=1 --bind-to core "$exe" render --workload isosurface \
    --camera cinema --images 2 --resolution 32x32 --cells 8 --policy no-gather \
    --compositor radix-k --threads 0 --out "$scratch/run.cdb" > "$scratch/log" 2>&1 ||
  { cat "$scratch/log"; exit 1; }
/usr/bin/python3 - "$scratch/run.cdb/run.json" <<'PY'
import json, sys
run = json.load(open(sys.argv[1]))
assert run["ranks_per_node"] == 2, run["ranks_per_node"]
assert run["threads_per_rank"] == 1 and run["tasks_on_calling_thread"], run
print("cluster recipe: 2 ranks per node, 1 core each, tasks on the calling thread")
PY
