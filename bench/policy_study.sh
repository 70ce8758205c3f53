#!/usr/bin/env bash
# The policy study of docs/PERFORMANCE.md: every policy against A1 over
# ranks x workload x camera x resolution x image type, 100 images each.
#   bench/policy_study.sh [OUT_DIR]      (default out/study; takes ~15 min on 2 cores)
# Each configuration is one `cinesched render --policy all --repeat 2
# --no-images` run (steady state, no file output: the paper's timings cover
# rendering and compositing only), whose
# speedup.csv and run.json files land in OUT_DIR/<config>/; the summary
# table is OUT_DIR/study.csv, and bench/study_table.py prints it as markdown
# beside the paper's figures.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/out/study}"
exe="${BUILD_DIR:-$root/build}/tools/cinesched"
images="${IMAGES:-100}"
. "$root/tools/env.sh"
mkdir -p "$out"
echo "ranks,workload,camera,resolution,image_type,policy,algorithm,batch_size,total_seconds,render_seconds,composite_seconds,gather_seconds,speedup_over_first" > "$out/study.csv"
for ranks in ${RANKS:-2 4}; do
  for workload in ${WORKLOADS:-imbalanced balanced}; do
    for camera in ${CAMERAS:-inverse-cinema cinema}; do
      for resolution in ${RESOLUTIONS:-512x512 1024x1024}; do
        for type in ${TYPES:-static explorable}; do
          name="p${ranks}_${workload}_${camera}_${resolution}_${type}"
          echo "== $name" >&2
          mpiexec -n "$ranks" "$exe" --log-level warn render --workload "$workload" \
            --camera "$camera" --images "$images" --type "$type" --resolution "$resolution" \
            --cells 64 --policy all --repeat 2 --no-images --out "$out/$name" > "$out/$name.log"
          tail -n +2 "$out/$name/speedup.csv" | sed "s/^/$ranks,$workload,$camera,$resolution,$type,/" >> "$out/study.csv"
        done
      done
    done
  done
done
echo "wrote $out/study.csv" >&2
