#!/usr/bin/env bash
# The output path end to end (issue: no data loss). Usage: output_safety.sh CINESCHED WORKDIR
# - a user's folder (with a run.json) is never replaced; a user's <out>.partial stays;
# - kill -9 at any moment leaves --out holding a complete database (the old or the new),
#   and the next run clears what the killed one left;
# - a run whose task fails exits 3 and the next run clears its staging directory;
# - a second run on the same --out is refused with exit 2 while the first runs;
# - a user's speedup.csv, and --trace/--dump-subimages inside --out, are refused up front.
set -u
exe="$1"
work="$2"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
run() { "$exe" --log-level warn render --cells 8 "$@"; }

# Files listed in a database's manifest, sorted, against those present.
complete_database() {
  local db="$1"
  [ -f "$db/.cinesched-database" ] || return 1
  local listed present
  listed=$(sed -n '/"files"/,/]/p' "$db/.cinesched-database" | grep -o '"[^"]*"' | tr -d '"' |
    grep -vx files | sort)
  present=$(ls -A "$db" | grep -vx .cinesched-database | sort)
  [ "$listed" = "$present" ] || return 1
  # data.csv lists exactly the images present
  local rows images
  rows=$(tail -n +2 "$db/data.csv" | wc -l)
  images=$(ls "$db" | grep -c '^image_')
  [ "$rows" -eq "$images" ] || return 1
  echo "$rows"
}

echo "== a user's folder holding a run.json"
mkdir project && echo '{"mine": 1}' >project/run.json && echo notes >project/notes.txt
run --images 2 --out project >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] || fail "user folder: exit $rc, expected 2"
grep -q "not a database this program wrote" out.txt || fail "user folder: message: $(cat out.txt)"
[ "$(cat project/notes.txt)" = notes ] && [ "$(cat project/run.json)" = '{"mine": 1}' ] ||
  fail "user folder: content changed"

echo "== a user's db.cdb.partial"
mkdir db.cdb.partial && echo keep >db.cdb.partial/thesis.tex
run --images 4 --out db.cdb >/dev/null 2>&1 || fail "first run failed"
[ "$(cat db.cdb.partial/thesis.tex 2>/dev/null)" = keep ] || fail "db.cdb.partial was touched"
[ "$(complete_database db.cdb)" = 4 ] || fail "first database incomplete"

echo "== kill -9 at any moment of a run that replaces a database"
for delay in 0.05 0.1 0.15 0.2 0.25 0.3 0.4 0.5 0.7 1.0; do
  # not through run(): $! must be cinesched itself, not a subshell around it
  "$exe" --log-level warn render --cells 8 --images 12 --out db.cdb >/dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
  rows=$(complete_database db.cdb) || { fail "killed after ${delay}s: db.cdb incomplete"; ls -A db.cdb; }
  case "$rows" in 4 | 12) ;; *) fail "killed after ${delay}s: db.cdb holds $rows images" ;; esac
  # what the next run keeps: it must end with no staging directory of ours
  run --images 4 --out db.cdb >after.txt 2>&1 || fail "run after the kill at ${delay}s: $(cat after.txt)"
  leftovers=$(ls -d db.cdb.partial-* db.cdb.lock 2>/dev/null)
  [ -z "$leftovers" ] || fail "left after the kill at ${delay}s and a new run: $leftovers"
done
[ "$(cat db.cdb.partial/thesis.tex 2>/dev/null)" = keep ] || fail "db.cdb.partial was touched"

echo "== a task that fails: exit 3, the old database kept, no staging left"
# A directory where a sub-image file must go makes a render task throw; every
# rank ends the run together (an Error, no abort), and the staging directory
# goes with it.
rm -rf dump && mkdir -p dump/rank0000_image0000.exr
run --images 4 --out db.cdb --dump-subimages dump >out.txt 2>&1
rc=$?
[ $rc -eq 3 ] || fail "failed task: exit $rc, expected 3: $(cat out.txt)"
grep -q "task 'R(0,0)' (render) failed" out.txt || fail "failed task: message: $(cat out.txt)"
[ "$(complete_database db.cdb)" = 4 ] || fail "failed task: db.cdb changed"
leftovers=$(ls -d db.cdb.partial-* db.cdb.lock 2>/dev/null)
[ -z "$leftovers" ] || fail "left after the failed task: $leftovers"
run --images 4 --out db.cdb >after.txt 2>&1 || fail "run after the failed task: $(cat after.txt)"
[ "$(cat db.cdb.partial/thesis.tex 2>/dev/null)" = keep ] || fail "db.cdb.partial was touched"

echo "== two runs on the same --out"
# The second must start while the first holds the lock; on a loaded machine
# the first may not have got there, or already be done: then try again.
# --repeat 100 keeps the first busy for ~17 s here: its repeats are steps of
# one Session now, and 20 of them ended before a second run in a fresh
# Debian root (~5 s to start there) reached the lock.
decided=0
for attempt in 1 2 3; do
  rm -rf busy.cdb
  "$exe" --log-level warn render --cells 8 --images 40 --resolution 512x512 --repeat 100 \
    --out busy.cdb >first.txt 2>&1 &
  first=$!
  for _ in $(seq 600); do
    [ -e busy.cdb.lock ] || ! kill -0 $first 2>/dev/null && break
    sleep 0.1
  done
  run --images 2 --out busy.cdb >second.txt 2>&1
  rc=$?
  kill -0 $first 2>/dev/null && overlapped=1 || overlapped=0
  wait $first
  first_rc=$?
  [ $overlapped -eq 1 ] || { echo "attempt $attempt: the runs did not overlap, again"; continue; }
  decided=1
  [ $rc -eq 2 ] || fail "second run: exit $rc, expected 2"
  grep -q "being written by another run" second.txt || fail "second run: message: $(cat second.txt)"
  [ $first_rc -eq 0 ] || fail "the first run failed: $(cat first.txt)"
  [ "$(complete_database busy.cdb)" = 40 ] || fail "busy.cdb is not the first run's 40 images"
  break
done
[ $decided -eq 1 ] || fail "two runs on the same --out never overlapped in 3 attempts"

echo "== a user's speedup.csv; --trace and --dump-subimages inside --out"
mkdir suite && echo mine >suite/speedup.csv
run --images 2 --policy all --out suite >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "speedup.csv' exists and was not written by cinesched" out.txt ||
  fail "speedup.csv: exit $rc: $(cat out.txt)"
[ "$(cat suite/speedup.csv)" = mine ] || fail "the user's speedup.csv changed"
run --images 2 --out db.cdb --trace db.cdb/trace.json >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--trace inside: exit $rc"
run --images 2 --out db.cdb --dump-subimages db.cdb/sub >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--dump-subimages inside: exit $rc"
[ "$(complete_database db.cdb)" = 4 ] || fail "db.cdb changed by refused runs"

echo "output_safety: $failures failures"
[ $failures -eq 0 ]
