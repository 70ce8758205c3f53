#!/usr/bin/env bash
# What colouring by the scalar costs: the same job coloured (the CLI's
# default, viridis over the auto range) and --flat, alternated over 3 rounds,
# on the wavelet contour of bench/throughput.sh (40 cinema views at 1024x1024,
# 2 ranks, no-gather, --repeat 2 so each run's figures are its steady second
# step, --no-images so file output does not hide the render). Prints
# "mode round N cold|steady ms/image render-ms/image" per run.
#
#   flock -x /work/cpu.lock bench/colour_cost.sh     (BUILD=build)
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/env.sh
build=${BUILD:-build}
work=out/colour_cost
mkdir -p "$work"
mesh=$work/wavelet.ply
[ -f "$mesh" ] || "$build/bench/wavelet_mesh" --out "$mesh" >/dev/null
# ms/image: total_seconds / images; render: busy render time per image, max over ranks.
row() {
  /usr/bin/python3 -c "
import json, sys
r = json.load(open(sys.argv[1] + '/run.json'))
print(sys.argv[2], '%.1f' % (1000 * r['total_seconds'] / r['images']),
      '%.1f' % (1000 * r['render_seconds'] / r['images']))" "$1" "$2"
}
for round in 1 2 3; do
  for mode in coloured flat; do
    flag=()
    [ $mode = flat ] && flag=(--flat)
    for repeat in 1 2; do  # 1: cold (a run of its own), 2: steady (the second step)
      out=$work/$mode-$round-r$repeat.cdb
      mpiexec -n 2 "$build/tools/cinesched" --log-level warn render --workload "mesh:$mesh" \
        --images 40 --resolution 1024x1024 --policy no-gather --repeat $repeat --no-images \
        "${flag[@]}" --out "$out" >/dev/null
      row "$out" "$mode round $round $([ $repeat = 1 ] && echo cold || echo steady)"
    done
  done
done
