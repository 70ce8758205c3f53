#!/bin/bash
# A cinesched render on a Slurm cluster: 64 ranks on 8 nodes, 8 ranks per
# node, 4 cores per rank (a 32-core node). Copy, then change the numbers and
# the paths: docs/CLUSTER.md says how to choose them.
#SBATCH --job-name=cinesched
#SBATCH --nodes=8
#SBATCH --ntasks-per-node=8
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
set -euo pipefail

# The output must be on a file system every node sees (a parallel file system,
# not a node's /tmp or burst buffer): every rank writes the images it owns, and
# the run refuses (exit 2) an --out the ranks do not all see.
OUT=${OUT:-$SCRATCH/cinesched/run.cdb}
CINESCHED=${CINESCHED:-cinesched}

# One core per oneTBB worker: --cpus-per-task cores bound to each rank, and
# --threads 0 (the default) takes them: the node's cores divided among its
# ranks, within the rank's binding. Without a binding of several cores, a rank bound to
# one core renders on its calling thread alone.
srun --ntasks-per-node="$SLURM_NTASKS_PER_NODE" --cpus-per-task="$SLURM_CPUS_PER_TASK" \
     --cpu-bind=cores \
     "$CINESCHED" render --workload isosurface --camera cinema --images 100 \
         --resolution 1024x1024 --cells 256 --policy no-gather --compositor radix-k \
         --budget 1GiB --threads 0 --out "$OUT"
