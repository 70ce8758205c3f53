#!/usr/bin/env bash
# replay checks itself against the recorded run: the recorded policy replayed on
# the recorded settings, beside the time the run took, in the text and the JSON; more than
# 10 % apart, a warning. A run.json whose total_seconds is made 3x what it was (a run on a
# machine busy with something else) must warn; replay's own figure must not move.
#   replay_check_test.sh CINESCHED WORKDIR RUN_JSON
set -euo pipefail
exe=$1 dir=$2 run_json=$3
py=/usr/bin/python3
rm -rf "$dir"
mkdir -p "$dir"
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
"$exe" replay "$run_json" >"$dir/text.txt" 2>"$dir/err.txt"
grep -Eq "^check: traditional recorded [0-9.e-]+ s, replayed [0-9.e-]+ s \([+-][0-9.]+ %\)" \
  "$dir/text.txt" || fail "no check line: $(cat "$dir/text.txt")"
"$py" - "$run_json" "$dir/slow.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
r["total_seconds"] *= 3
json.dump(r, open(sys.argv[2], "w"))
PY
"$exe" replay "$dir/slow.json" --policy no-gather --json >"$dir/slow_out.json" 2>"$dir/slow_err.txt"
grep -q "warning: the recorded run (traditional) took .* more than 10 %" "$dir/slow_err.txt" ||
  fail "no warning for a run 3x its replay: $(cat "$dir/slow_err.txt")"
"$exe" replay "$run_json" --policy no-gather --json >"$dir/out.json" 2>/dev/null
"$py" - "$dir/out.json" "$dir/slow_out.json" <<'PY'
import json, sys
good, slow = (json.load(open(f))[0]["recorded_check"] for f in sys.argv[1:])
assert good["policy"] == "traditional" and good["tolerance"] == 0.1, good
assert slow["within_tolerance"] is False, slow
assert abs(slow["recorded_seconds"] - 3 * good["recorded_seconds"]) < 1e-9 * slow["recorded_seconds"], (good, slow)
assert slow["replayed_seconds"] == good["replayed_seconds"], (good, slow)
assert abs(slow["error"] - (slow["replayed_seconds"] / slow["recorded_seconds"] - 1)) < 1e-12, slow
PY
# The recorded run (2 ranks on one node, no budget) composited in place: replay says so,
# models the same on its own node, and as messages at a named network's own rates.
grep -q "^composites in place (recorded: shared, asked: auto): " "$dir/text.txt" ||
  fail "no in-place transport line: $(cat "$dir/text.txt")"
"$exe" replay "$run_json" --policy no-gather --network cab --json >"$dir/cab.json" 2>/dev/null
"$exe" replay "$run_json" --policy no-gather --network cab >"$dir/cab.txt" 2>/dev/null
grep -q "^composites as messages (recorded: shared, asked: auto): as messages over cab" \
  "$dir/cab.txt" || fail "no messages transport line over cab: $(cat "$dir/cab.txt")"
# A run.json from before composite_transport_used that asked for messages;
# one that records its auto composites fell back to messages although no
# byte was sent (what the inference alone would take for in place); and one
# from before the record under auto, which replay infers.
"$py" - "$run_json" "$dir/messages.json" "$dir/fell_back.json" "$dir/inferred.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["composite_transport_used"] == "shared", r["composite_transport_used"]
calls = r["composite_transport_calls"]
old = dict(r)
del old["composite_transport_used"], old["composite_transport_calls"]
json.dump(dict(old, composite_transport="messages"), open(sys.argv[2], "w"))
calls = {k: 0 for k in calls}
calls["composites_as_messages"] = 4
json.dump(dict(r, composite_transport_used="messages", composite_transport_calls=calls), open(sys.argv[3], "w"))
json.dump(old, open(sys.argv[4], "w"))
PY
for f in messages fell_back inferred; do
  "$exe" replay "$dir/$f.json" --policy no-gather --json >"$dir/${f}_out.json" 2>/dev/null
done
"$py" - "$dir/out.json" "$dir/cab.json" "$dir/messages_out.json" "$dir/fell_back_out.json" "$dir/inferred_out.json" <<'PY'
import json, sys
here, cab, messages, fell_back, inferred = (json.load(open(f))[0]["assumptions"] for f in sys.argv[1:])
t = here["composite_transport"]
assert (t["modelled"], t["recorded"], t["requested"], t["used"], t["basis"]) == ("shared", "shared", "auto", "shared", "recorded"), t
assert "composite_transport_used" in t["note"], t
t = fell_back["composite_transport"]
assert (t["modelled"], t["recorded"], t["used"], t["basis"]) == ("messages", "messages", "messages", "recorded"), t
t = inferred["composite_transport"]
assert (t["modelled"], t["used"], t["basis"]) == ("shared", None, "inferred"), t
assert "inferred" in t["note"], t
assert "in-place" in here["network"]["note"], here["network"]
t = cab["composite_transport"]
assert (t["modelled"], t["recorded"]) == ("messages", "shared"), t
assert "none of its composite times" in t["note"], t
assert cab["network"]["note"] == "cab" and cab["network"]["scan_pixels_per_second"] == 2.95e9 / 2, cab
t = messages["composite_transport"]
assert (t["modelled"], t["recorded"], t["requested"], t["basis"]) == ("messages", "messages", "messages", "asked"), t
assert "in-place" not in messages["network"]["note"], messages["network"]
PY
# What the writes cost, and that it leaves out the node's other ranks writing at once.
grep -Eq "^writes png at [0-9.e+-]+ ms per image: each image costs the recorded run's write time" \
  "$dir/text.txt" || fail "no writes line: $(cat "$dir/text.txt")"
"$py" - "$dir/out.json" <<'PY'
import json, sys
w = json.load(open(sys.argv[1]))[0]["assumptions"]["writes"]
assert w["format"] == "png" and w["seconds_per_image"] > 0, w
assert "whatever the other ranks of its node write" in w["note"], w
PY
echo "replay check: stated, and a warning beyond 10 %; the composite transport and the writes stated"
