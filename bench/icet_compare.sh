#!/usr/bin/env bash
# Compositing against IceT, in one window: `cinesched render --no-images` of 20 cinema views
# (1024x768, static, radix-k) timed by the CLI, then bench/icet_compare on the same job's
# sub-images (--dump-subimages): IceT's radix-k collected to rank 0 beside cinesched's C(i)
# and its no-gather batch, 0 mismatched pixels required. Three jobs: the imbalanced workload
# at 2 ranks, the same at 4 ranks (oversubscribed on a 2-core machine: waiting ranks spin,
# so its times mislead), and the wavelet contour mesh (bench/wavelet_mesh) at 2 ranks.
#
#   flock -x /work/cpu.lock bench/icet_compare.sh     (BUILD=build IMAGES=20 RES=1024x768)
#
# JOBS (default "imbalanced-2 imbalanced-4 mesh-2 with-png") picks which of the jobs below run.
#
# Needs a build configured with -DIceT_DIR=<IceT install>/lib (docs/PERFORMANCE.md,
# "Compositing against IceT"); without it says so and exits 2. Per job it prints, in ms per
# image: icet_compare's passes 1 (cold) and 3 (steady) of IceT, C(i) and the batch on the
# same sub-images, wall and thread CPU time, through messages and through node-shared memory
# (a second table); the CLI's C(i) (render-then-composite:
# composite_seconds / images, the time compositing ran, and with composite_wait_seconds the
# wall time) and no-gather batch, cold (--repeat 1) and steady (the third of --repeat 3);
# then the ratios to IceT: the CLI's running time against IceT's CPU time, and the same
# inputs' wall time against IceT's. Output under
# OUT (default out/icet_compare; the mesh is made once and kept there).
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/env.sh

build=${BUILD:-build}
images=${IMAGES:-20}
res=${RES:-1024x768}
[[ $images =~ ^[1-9][0-9]*$ ]] || { echo "IMAGES='$images': expected a positive count" >&2; exit 2; }
[[ $res =~ ^[1-9][0-9]*x[1-9][0-9]*$ ]] || { echo "RES='$res': expected WxH" >&2; exit 2; }
for exe in tools/cinesched bench/wavelet_mesh; do
  [[ -x $build/$exe ]] || { echo "$build/$exe is missing: build it first (tools/build.sh)" >&2; exit 2; }
done
if [[ ! -x $build/bench/icet_compare ]]; then
  cat >&2 <<EOF
$build/bench/icet_compare is missing: CMake found no IceT when it configured $build.
IceT (Kitware, BSD licence) is not a Debian package and is not part of this project: install
it with its MPI layer (its OpenGL layers are not needed), then configure this build with
  cmake -S . -B $build -DIceT_DIR=<IceT's install prefix>/lib
and build the icet_compare target.
EOF
  exit 2
fi

top=${OUT:-out/icet_compare}
mkdir -p "$top"
mesh=$top/wavelet.ply
[[ -s $mesh ]] || "$build/bench/wavelet_mesh" --out "$mesh" >"$top/wavelet_mesh.log"
py=/usr/bin/python3 # Debian's (a pyenv python3 may shadow it)

cli() {
  local ranks=$1
  shift
  mpiexec --oversubscribe -n "$ranks" "$build/tools/cinesched" --log-level warn render "$@"
}

# job NAME RANKS WORKLOAD
job() {
  local name=$1 ranks=$2 workload=$3 d=$top/$1
  local args=(--workload "$workload" --camera cinema --images "$images" --resolution "$res"
    --type static --compositor radix-k --no-images)
  rm -rf "$d/dump" # this script's own output of an earlier run
  mkdir -p "$d"
  echo "== $name: dumping the sub-images" >&2
  cli "$ranks" "${args[@]}" --policy render-then-composite --dump-subimages "$d/dump" \
    --out "$d/dump_run" >"$d/dump.log"
  for p in render-then-composite no-gather; do
    for t in messages shared; do
      echo "== $name: $p through $t, cold (--repeat 1) and steady (--repeat 3)" >&2
      cli "$ranks" "${args[@]}" --policy "$p" --composite-transport "$t" --repeat 1 \
        --out "$d/$p-$t-cold" >"$d/$p-$t-cold.log"
      cli "$ranks" "${args[@]}" --policy "$p" --composite-transport "$t" --repeat 3 \
        --out "$d/$p-$t-steady" >"$d/$p-$t-steady.log"
    done
  done
  echo "== $name: IceT beside cinesched on the dumped sub-images" >&2
  mpiexec --oversubscribe -n "$ranks" "$build/bench/icet_compare" --dump "$d/dump" --passes 3 \
    | tee "$d/icet_compare.log" >&2
  "$py" - "$name" "$ranks" "$d" <<'PY'
import glob, json, os, sys
name, ranks, d = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def run_json(out):
    files = glob.glob(os.path.join(out, "**", "run.json"), recursive=True)
    if len(files) != 1:
        sys.exit(f"{out}: expected one run.json, found {files}")
    return json.load(open(files[0]))

def cli_ms(policy, when, transport="messages"):
    r = run_json(os.path.join(d, f"{policy}-{transport}-{when}"))
    n = r["images"]
    running = 1e3 * r["composite_seconds"] / n
    wait = r.get("composite_wait_seconds")
    return running, (running + 1e3 * wait / n) if wait is not None else None

icet = None
for line in open(os.path.join(d, "icet_compare.log")):
    if line.startswith('{"icet_compare"'):
        icet = json.loads(line)["icet_compare"]
if icet is None or icet["mismatched_pixels"] != 0 or icet["shared_mismatched_images"] != 0:
    sys.exit(f"{name}: icet_compare found mismatched pixels or printed no result")
passes = icet["passes"]
shared_unlike = icet["shared_mismatched_images"]
over = " (oversubscribed: waiting ranks spin)" if ranks > os.cpu_count() else ""
print(f"\n{name}: {ranks} ranks{over}, {icet['images']} images {icet['width']}x{icet['height']}, "
      f"0 of {icet['images'] * icet['width'] * icet['height']} pixels mismatched, "
      f"{icet['depth_ties']} with fragments at equal depth")
both = lambda p, k: f"{p[k + '_ms']:.3f} ({p[k + '_cpu_ms']:.3f})"
wall = lambda w: f" ({w:.3f})" if w is not None else ""

# One table: the message path's (with IceT with depth beside) or the shared path's.
def table(transport, suffix, with_depth):
    print("| heap | IceT: wall (cpu) | " + ("IceT with depth: wall (cpu) | " if with_depth else "")
          + "C(i) same inputs: wall (cpu) | batch same inputs: wall (cpu) "
          "| C(i) in-run: running (wall) | batch in-run: running (wall) "
          "| C(i) / IceT: in-run, same inputs | batch / IceT: in-run, same inputs |")
    print("|---" * (9 if with_depth else 8) + "|")
    for when, p in (("cold", passes[0]), ("steady", passes[-1])):
        ci, ci_wall = cli_ms("render-then-composite", when, transport)
        mc, mc_wall = cli_ms("no-gather", when, transport)
        # The CLI's running time against IceT's CPU time; the same inputs wall against wall.
        icet = p["icet_cpu_ms"]
        depth = f" {both(p, 'icet_with_depth')} |" if with_depth else ""
        print(f"| {when} | {both(p, 'icet')} |{depth} {both(p, 'ci' + suffix)} "
              f"| {both(p, 'batch' + suffix)} | {ci:.3f}{wall(ci_wall)} | {mc:.3f}{wall(mc_wall)} "
              f"| {ci / icet:.2f}x, {p['ci' + suffix + '_ms'] / p['icet_ms']:.2f}x "
              f"| {mc / icet:.2f}x, {p['batch' + suffix + '_ms'] / p['icet_ms']:.2f}x |")

table("messages", "", True)
print(f"\n{name}, through node-shared memory (--composite-transport shared; the same "
      f"inputs in a SharedArena, {shared_unlike} images unlike the message path's):")
table("shared", "_shared", False)
PY
}

jobs=" ${JOBS:-imbalanced-2 imbalanced-4 mesh-2 with-png} "
for j in $jobs; do
  case $j in
    imbalanced-2 | imbalanced-4 | mesh-2 | with-png) ;;
    *) echo "JOBS: unknown job '$j' (allowed: imbalanced-2 imbalanced-4 mesh-2 with-png)" >&2; exit 2 ;;
  esac
done
[[ $jobs == *" imbalanced-2 "* ]] && job imbalanced-2 2 imbalanced
[[ $jobs == *" imbalanced-4 "* ]] && job imbalanced-4 4 imbalanced
[[ $jobs == *" mesh-2 "* ]] && job mesh-2 2 "mesh:$mesh"
[[ $jobs == *" with-png "* ]] || exit 0

# What composite_seconds measures when PNG writes share the cores (A1: every C(i) after the
# first beside the write of image i-1 on rank 0): the time compositing ran, and apart the
# time it waited for a core.
d=$top/with-png
rm -rf "$d" # this script's own output of an earlier run
echo "== imbalanced-2 with every PNG written: traditional, --repeat 3" >&2
cli 2 --workload imbalanced --camera cinema --images "$images" --resolution "$res" --type static \
  --compositor radix-k --policy traditional --composite-transport messages --repeat 3 \
  --out "$d" >"$d.log"
"$py" - "$d/run.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
n = r["images"]
ms = lambda s: 1e3 * s / n
print(f"\nimbalanced-2, traditional, every PNG written (steady, third of --repeat 3), ms per image:")
print("| rank | composite running (composite_seconds) | waiting for a core (composite_wait_seconds) | wall |")
print("|---|---|---|---|")
for p in r["per_rank"]:
    c, w = p["composite_seconds"], p["composite_wait_seconds"]
    print(f"| {p['rank']} | {ms(c):.3f} | {ms(w):.3f} | {ms(c + w):.3f} |")
PY
