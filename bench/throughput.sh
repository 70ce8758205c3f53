#!/usr/bin/env bash
# Issue 14: images per second end to end, every image written, on ParaView's wavelet contour
# (bench/wavelet_mesh: the Wavelet source on [-63,64]^3 contoured at 157, binary PLY), at 2 ranks,
# beside the bounds: Embree's bare ray rate on the same rays of the same rank blocks
# (bench/bare_rays) and the encoder's own rate on the same pixels (bench/encode_rate).
#
#   bench/throughput.sh     (IMAGES=40 RES=1024x1024 TYPE=static|explorable ROUNDS=4 BUILD=build
#                            MESH=file.ply PVBATCH=1)
#
# MESH: another PLY mesh instead of bench/wavelet_mesh's (e.g. ParaView's own contour, exported
# by `pvbatch bench/pvbatch_cinema.py --export FILE.ply`); its results go to
# out/throughput/<mesh name>-TYPE-RES-IMAGES/. PVBATCH=1 (static only; needs pvbatch and an X
# display, e.g. Xvfb): each round also runs ParaView on the same job, 2 ranks, the same cinema
# views, every PNG written (bench/pvbatch_cinema.py), and the table shows it beside the policies.
#
# Per round: `render --policy all --repeat 2` (steady state: each policy's second run), one cold
# run per policy in a process of its own (--repeat 1; adaptive gets the round's measured
# traditional run as --costs, as --policy all gives it), bare_rays on both rank blocks at once
# (each on one thread, as the 2-rank run has), encode_rate on the steady no-gather database.
# Prints the markdown table of the medians over rounds (bench/throughput_table.py) and writes
# it with the csv files under out/throughput/TYPE-RES-IMAGES/. The mesh is made once and kept
# in out/throughput/wavelet.ply (remove it to make it again). Nothing is deleted: the CLI
# replaces only databases it wrote. Per round the CLI runs 7 times; run it on a quiet machine.
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/env.sh

build=${BUILD:-build}
images=${IMAGES:-40}
res=${RES:-1024x1024}
type=${TYPE:-static}
rounds=${ROUNDS:-4}
[[ $images =~ ^[1-9][0-9]*$ ]] || { echo "IMAGES='$images': expected a positive count" >&2; exit 2; }
[[ $rounds =~ ^[1-9][0-9]*$ ]] || { echo "ROUNDS='$rounds': expected a positive count" >&2; exit 2; }
[[ $res =~ ^[1-9][0-9]*x[1-9][0-9]*$ ]] || { echo "RES='$res': expected WxH" >&2; exit 2; }
[[ $type == static || $type == explorable ]] || {
  echo "TYPE='$type': expected static or explorable" >&2
  exit 2
}
for exe in tools/cinesched bench/wavelet_mesh bench/bare_rays bench/encode_rate; do
  [[ -x $build/$exe ]] || {
    echo "$build/$exe is missing: build with -DCINESCHED_BUILD_BENCH=ON (tools/build.sh)" >&2
    exit 2
  }
done

top=out/throughput
out=$top/$type-$res-$images
mesh=$top/wavelet.ply
if [[ -n ${MESH:-} ]]; then
  [[ -s $MESH ]] || { echo "MESH='$MESH': no such mesh file" >&2; exit 2; }
  mesh=$MESH
  out=$top/$(basename "$mesh" .ply)-$type-$res-$images
fi
pvbatch=${PVBATCH:-0}
if [[ $pvbatch == 1 ]]; then
  [[ $type == static ]] || { echo "PVBATCH=1: ParaView writes static PNG images only" >&2; exit 2; }
  command -v pvbatch >/dev/null || { echo "PVBATCH=1: pvbatch is not installed" >&2; exit 2; }
fi
policies=(traditional render-then-composite multi-composite no-gather pipelined adaptive)
mkdir -p "$out"
if [[ ! -s $mesh ]]; then
  "$build/bench/wavelet_mesh" --out "$mesh" # writes a temporary name, renamed when complete
fi

run() { mpiexec --oversubscribe -n 2 "$build/tools/cinesched" --log-level warn render "$@"; }
args=(--workload "mesh:$mesh" --camera cinema --images "$images" --resolution "$res"
  --type "$type")
for r in $(seq "$rounds"); do
  d=$out/round$r
  mkdir -p "$d/cold"
  echo "== round $r of $rounds: steady state, every policy (--repeat 2)" >&2
  run "${args[@]}" --policy all --repeat 2 --out "$d/steady" >"$d/steady.log"
  for p in "${policies[@]}"; do
    echo "== round $r of $rounds: cold, $p" >&2
    costs=()
    [[ $p == adaptive ]] && costs=(--costs "$d/steady/traditional.cdb/run.json")
    run "${args[@]}" --policy "$p" --repeat 1 "${costs[@]}" --out "$d/cold/$p.cdb" \
      >"$d/cold-$p.log"
  done
  echo "== round $r of $rounds: bounds (bare Embree on both blocks, the encoder)" >&2
  bare=()
  for rank in 0 1; do
    "$build/bench/bare_rays" --mesh "$mesh" --ranks 2 --rank "$rank" --views "$images" \
      --resolution "$res" --type "$type" --json >"$d/bare_rays$rank.json" &
    bare+=($!)
  done
  status=0
  for pid in "${bare[@]}"; do wait "$pid" || status=$?; done
  ((status == 0)) || exit "$status"
  "$build/bench/encode_rate" --db "$d/steady/no-gather.cdb" --json >"$d/encode_rate.json"
  if [[ $pvbatch == 1 ]]; then
    echo "== round $r of $rounds: pvbatch on the same job" >&2
    mpiexec --oversubscribe -n 2 pvbatch bench/pvbatch_cinema.py --images "$images" \
      --resolution "$res" --out "$d/pvbatch" 2>"$d/pvbatch.log" | grep '^{' >"$d/pvbatch.json"
  fi
done
/usr/bin/python3 bench/throughput_table.py "$out" "$rounds" "${policies[@]}"
