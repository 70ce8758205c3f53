#!/usr/bin/env bash
# A first (cold) run against a steady one, per policy: one run without the setup touch of
# the image memory (--no-first-touch), one run as the CLI does it, and the second of two
# runs (--repeat 2). Five rounds each; prints the median round by total seconds.
# Usage: bench/cold_vs_steady.sh   (TYPE=static|explorable RES=WxH; 2 ranks, no image files)
set -euo pipefail
cd "$(dirname "$0")/.."
. tools/env.sh
cfg="--workload imbalanced --camera inverse-cinema --images 40 --type ${TYPE:-static} --resolution ${RES:-512x512} --cells 64"
for p in traditional no-gather; do
 for mode in "cold-notouch:--no-first-touch" "cold:" "steady:--repeat 2"; do
  name=${mode%%:*}; flags=${mode#*:}
  for k in 1 2 3 4 5; do
   mpiexec -n 2 build/tools/cinesched --log-level warn render $cfg --policy $p $flags --no-images --out out/cold_vs_steady/$p.cdb >/dev/null
   /usr/bin/python3 -c "import json;r=json.load(open('out/cold_vs_steady/$p.cdb/run.json'));print(r['setup_seconds'],r['total_seconds'],r['render_seconds'],r['composite_seconds'],r['run_minor_page_faults'])"
  done | sort -k2 -n | sed -n 3p | awk -v p=$p -v m=$name '{printf "%-12s %-13s setup %.3f total %.3f render %.3f composite %.3f faults %d\n", p, m, $1, $2, $3, $4, $5}'
 done
done
