#!/usr/bin/env bash
# cinesched study end to end (issue: study CLI). Usage:
#   study_cli_test.sh CINESCHED WORKDIR MPIEXEC [MPIEXEC FLAGS...]
# - at 2 ranks, cells at 2 ranks are measured and cells at 8 and 27 simulated,
#   every row says which and the tables are written;
# - a study directory is not run over without --resume, nor resumed on another
#   network than its cells ran on, and --resume of a
#   complete study keeps every row as it was;
# - a study killed with SIGKILL once its first configuration is written,
#   then resumed, ends with the same cells, and keeps what the kill left.
set -euo pipefail
exe=$1 dir=$2
shift 2
mpiexec=("$@")
rm -rf "$dir"
mkdir -p "$dir"
cd "$dir"
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
cat >c.json <<'JSON'
{"name": "e2e", "cells": 16, "images": [6], "resolutions": ["64x64"],
 "policies": ["traditional", "no-gather", "adaptive"],
 "phases": [{"name": "here", "ranks": [2], "workloads": ["imbalanced", "balanced"]},
            {"name": "far", "ranks": [8, 27], "image_types": ["static", "explorable"]}]}
JSON
study() { "${mpiexec[@]}" 2 "$exe" --log-level warn study --config c.json --no-plots "$@"; }
# The factors of each row (its first 13 columns: phase .. batch_size).
cells() { tail -n +2 "$1" | cut -d, -f1-12 | sort; }

echo "== a study at 2 ranks"
study --out s >out1.txt
rows=$(tail -n +2 s/results.csv | wc -l)
[ "$rows" -eq 18 ] || fail "expected 18 rows (6 measured, 12 simulated), got $rows"
[ "$(grep -c '^here,measured,' s/results.csv)" -eq 6 ] || fail "measured rows"
[ "$(grep -c '^far,simulated,' s/results.csv)" -eq 12 ] || fail "simulated rows"
grep -q '^here,measured,traditional,A1,imbalanced,cinema,static,6,64x64,2,unlimited,16,' \
  s/results.csv || fail "a measured row's factors"
[ "$(grep -c '"mode": "simulated"' s/results.json)" -eq 12 ] || fail "results.json"
for f in figure1 figure2 figure4 table1 table2 summary; do
  [ -s "s/tables/$f.$([ $f = summary ] && echo md || echo csv)" ] || fail "tables/$f missing"
done
grep -q "Spearman" out1.txt || fail "no Spearman line"
grep -q "<table>" s/report.html && grep -q "Spearman" s/report.html || fail "report.html"
[ -s s/costs/imbalanced-cinema-static-64x64-6-c16.json ] || fail "no synth-trace costs"
[ -s s/runs/here-imbalanced-cinema-static-6-64x64-p2-unlimited/traditional.cdb/run.json ] ||
  fail "no run.json of a measured cell"

echo "== no run over a study without --resume; --resume of a complete one keeps it"
before=$(md5sum s/results.csv)
if study --out s 2>err.txt; then fail "ran over a study"; else rc=$?; fi
[ "$rc" -eq 2 ] || fail "exit $rc, expected 2"
grep -q "holds a study already; continue it with --resume" err.txt || fail "$(cat err.txt)"
study --out s --resume >out2.txt 2>err2.txt
[ "$(md5sum s/results.csv)" = "$before" ] || fail "--resume of a complete study changed results.csv"
echo '{"name": "other"}' >other.json
if "${mpiexec[@]}" 2 "$exe" study --config other.json --out s --resume 2>err3.txt; then
  fail "resumed with another config"
fi
grep -q "holds a study of another config" err3.txt || fail "$(cat err3.txt)"
# The same config whose default network was another then: refused, not mixed.
cp -r s s_old
sed -i '0,/^far,simulated,.*,cab$/s/,cab$/,gemini/' s_old/results.csv
grep -q ',gemini$' s_old/results.csv || fail "no simulated row to age"
if study --out s_old --resume 2>err4.txt; then fail "resumed cells of another network"; fi
grep -q "holds cells simulated on network 'gemini', and this config runs on 'cab'" err4.txt ||
  fail "$(cat err4.txt)"

echo "== a simulated configuration that fails on rank 0 alone"
# Costs to reuse that look whole but lack the render costs: rank 0, which
# simulates, fails alone; every rank must end with its message (exit 3).
mkdir -p crippled/costs
for f in s/costs/*.json; do
  /usr/bin/python3 - "$f" "crippled/costs/$(basename "$f")" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
for counts in d["rank_counts"]:
    for r in counts["per_rank"]:
        del r["render_costs"]
json.dump(d, open(sys.argv[2], "w"))
PY
done
rc=0
timeout 120 "${mpiexec[@]}" 2 "$exe" --log-level warn study --config c.json --no-plots \
  --out bad --reuse-costs crippled >out5.txt 2>err5.txt || rc=$?
[ "$rc" -eq 3 ] || fail "crippled costs: exit $rc, expected 3: $(cat err5.txt)"
grep -q "^cinesched study: .*crippled\|^cinesched study: .*bad/costs" err5.txt ||
  fail "crippled costs: $(cat err5.txt)"

echo "== killed after its first configuration, then resumed"
kill_tree() {
  kill -STOP "$1" 2>/dev/null || true
  for child in $(pgrep -P "$1"); do kill_tree "$child"; done
  kill -9 "$1" 2>/dev/null || true
}
study --out k >killed.txt 2>&1 &
pid=$!
for _ in $(seq 600); do
  [ -f k/results.csv ] && break
  sleep 0.05
done
kill_tree $pid
wait $pid 2>/dev/null || true
[ -f k/results.csv ] || fail "the killed study wrote no results.csv"
kept=$(tail -n +2 k/results.csv | wc -l)
[ $((kept % 3)) -eq 0 ] || fail "a kill left $kept rows, not whole configurations of 3"
cp k/results.csv kept.csv
study --out k --resume >resumed.txt
[ "$(cells k/results.csv)" = "$(cells s/results.csv)" ] || fail "the resumed study has other cells"
# What the kill left is kept as it was, not measured again.
head -n $((kept + 1)) k/results.csv | cmp -s - kept.csv || fail "the kept rows changed"
echo "killed with $kept rows, resumed to $(tail -n +2 k/results.csv | wc -l)"
echo PASS
