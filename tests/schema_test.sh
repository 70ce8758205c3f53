#!/usr/bin/env bash
# The JSON the program writes conforms to the versioned schemas of docs/schema/:
# replay --json on a trace, a run.json and a synth-trace file (every policy, a budget,
# radix-k, adaptive's policy_details), the run.json replay recorded (with what its
# composites took), and a study's results.json. Usage:
#   schema_test.sh CINESCHED SCHEMA_DIR WORKDIR TRACE RUN_JSON SYNTH_TRACE RESULTS_JSON
set -euo pipefail
exe=$1 schemas=$2 dir=$3 trace=$4 run_json=$5 synth=$6 results=$7
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3  # Debian's, with python3-jsonschema (tools/install_deps.sh)
rm -rf "$dir"
mkdir -p "$dir"
"$exe" replay "$trace" --policy all --json >"$dir/trace_all.json"
"$exe" replay "$trace" --policy no-gather --budget 48KiB --compositor radix-k --json \
  >"$dir/trace_budget.json"
"$exe" replay "$run_json" --policy adaptive --json >"$dir/runjson_adaptive.json"
"$exe" replay "$synth" --ranks 27 --policy all --json >"$dir/synth_all.json"
"$py" "$here/validate_json.py" "$schemas/replay.schema.json" "$dir"/*.json
"$py" "$here/validate_json.py" "$schemas/run.schema.json" "$run_json"
"$py" "$here/validate_json.py" "$schemas/results.schema.json" "$results"
# The checks bite: a prediction without its assumptions is refused.
"$py" - "$dir/trace_all.json" "$dir/broken.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
del p[0]["assumptions"]["network"]["scan_pixels_per_second"]
json.dump(p, open(sys.argv[2], "w"))
PY
if "$py" "$here/validate_json.py" "$schemas/replay.schema.json" "$dir/broken.json"; then
  echo "FAIL: a prediction without its scan rate passed the schema" >&2
  exit 1
fi
# run.json records what its composites took, and replay says it used that
# record; a run.json recording an unknown transport is refused.
"$py" - "$run_json" "$dir/runjson_adaptive.json" "$dir/run_broken.json" <<'PY'
import json, sys
run = json.load(open(sys.argv[1]))
calls = run["composite_transport_calls"]
assert run["composite_transport_used"] in ("shared", "messages", "mixed"), run["composite_transport_used"]
assert sum(calls.values()) > 0, calls
t = json.load(open(sys.argv[2]))[0]["assumptions"]["composite_transport"]
assert t["basis"] == "recorded" and t["used"] == run["composite_transport_used"], t
run["composite_transport_used"] = "sometimes"
json.dump(run, open(sys.argv[3], "w"))
PY
if "$py" "$here/validate_json.py" "$schemas/run.schema.json" "$dir/run_broken.json" 2>/dev/null; then
  echo "FAIL: a run.json with composite_transport_used 'sometimes' passed the schema" >&2
  exit 1
fi
echo "schemas: every output conforms"
