#!/usr/bin/env bash
# The main job on the built-in default scene: installs what is missing,
# builds, renders a Cinema database of the isosurface workload coloured by
# its scalar (the scene to look at, with its viewer), then renders the
# paper's imbalanced inverse-cinema case on 2 MPI ranks under every policy
# and prints the speed-up table over the traditional algorithm (A1). One run
# each: one-time costs (BVH build, first touch of the image memory) are
# reported apart, so the per-step columns are steady state from the first image.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/install_deps.sh"
"$root/tools/build.sh"
. "$root/tools/env.sh"
out="${OUT:-$root/out/demo}"
cinesched="${BUILD_DIR:-$root/build}/tools/cinesched"
mpiexec -n 2 "$cinesched" render \
  --workload isosurface --camera cinema --images 40 --type static \
  --resolution 512x512 --cells 64 --colour-map viridis --policy no-gather \
  --out "$out/isosurface.cdb"
echo
mpiexec -n 2 "$cinesched" render \
  --workload imbalanced --camera inverse-cinema --images 40 --type static \
  --resolution 512x512 --cells 64 --policy all --out "$out/policies"
echo
echo "The scene: open file://$out/isosurface.cdb/index.html in a browser (drag or arrow keys turn it)"
echo "Cinema databases (one per policy) are in $out/policies; the table is also in $out/policies/speedup.csv"
echo "Note: 2 ranks on 2 cores; waiting MPI ranks spin, so timings on a loaded machine mislead."
