#!/usr/bin/env bash
# The main job on the built-in default scene: installs what is missing,
# builds, renders a small Cinema database on 2 MPI ranks under every policy
# (each twice, reporting the second, steady-state run, as an in situ code
# rendering every time step sees it) and prints the speed-up table over the
# traditional algorithm (A1).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/install_deps.sh"
"$root/tools/build.sh"
. "$root/tools/env.sh"
out="${OUT:-$root/out/demo}"
mpiexec -n 2 "${BUILD_DIR:-$root/build}/tools/cinesched" render \
  --workload imbalanced --camera inverse-cinema --images 40 --type static \
  --resolution 512x512 --cells 64 --policy all --repeat 2 --out "$out"
echo
echo "Cinema databases (one per policy) are in $out; the table is also in $out/speedup.csv"
echo "Note: 2 ranks on 2 cores; waiting MPI ranks spin, so timings on a loaded machine mislead."
