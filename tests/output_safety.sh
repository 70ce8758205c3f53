#!/usr/bin/env bash
# The output path end to end (issue: no data loss). Usage: output_safety.sh CINESCHED WORKDIR
# - a user's folder (with a run.json) is never replaced; a user's <out>.partial is refused
#   and stays;
# - kill -9 at any moment leaves --out holding a complete database (the old or the new),
#   and the next run clears what the killed one left;
# - a run whose task fails exits 3 and the next run clears its staging directory;
# - a second run on the same --out is refused with exit 2 while the first runs;
# - a user's speedup.csv, and --trace/--dump-subimages inside --out, are refused up front;
# - --policy all is one database: a kill at any moment leaves the old set or the new one,
#   whole; a failure leaves the old one and nothing beside; it never mixes with a database
#   of one policy, in either direction.
set -u
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe="$1"
work="$2"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
run() { "$exe" --log-level warn render --cells 8 "$@"; }

. "$here/database_checks.sh"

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
run --images 4 --out db.cdb >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "db.cdb.partial' is in the way" out.txt || fail "db.cdb.partial: exit $rc: $(cat out.txt)"
[ -e db.cdb ] && fail "db.cdb.partial: --out was written"
[ "$(cat db.cdb.partial/thesis.tex 2>/dev/null)" = keep ] || fail "db.cdb.partial was touched"
mv db.cdb.partial users-partial
run --images 4 --out db.cdb >/dev/null 2>&1 || fail "first run failed"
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
[ $rc -eq 2 ] && grep -q "suite' is not a database this program wrote" out.txt ||
  fail "speedup.csv: exit $rc: $(cat out.txt)"
[ "$(cat suite/speedup.csv)" = mine ] || fail "the user's speedup.csv changed"
run --images 2 --out db.cdb --trace db.cdb/trace.json >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--trace inside: exit $rc"
run --images 2 --out db.cdb --dump-subimages db.cdb/sub >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--dump-subimages inside: exit $rc"
[ "$(complete_database db.cdb)" = 4 ] || fail "db.cdb changed by refused runs"

echo "== --policy all: one database, never mixed with a database of one policy"
run --images 2 --policy all --out db.cdb >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "is a database of one image set" out.txt ||
  fail "--policy all over one policy's database: exit $rc: $(cat out.txt)"
[ "$(complete_database db.cdb)" = 4 ] || fail "db.cdb changed by --policy all"
run --images 2 --policy all --out set >out.txt 2>&1 || fail "--policy all: $(cat out.txt)"
[ "$(complete_set set)" = 2 ] || { fail "--policy all: set incomplete"; ls -A set; }
run --images 2 --policy traditional --out set >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "is a directory of one database per policy" out.txt ||
  fail "one policy over --policy all's database: exit $rc: $(cat out.txt)"
[ "$(complete_set set)" = 2 ] || fail "the set changed by a single policy's run"
run --images 2 --policy all --out set --trace set/trace.json >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--policy all --trace inside: exit $rc"
run --images 2 --policy all --out set --dump-subimages set/sub >out.txt 2>&1
rc=$?
[ $rc -eq 2 ] && grep -q "inside the database" out.txt || fail "--policy all --dump-subimages inside: exit $rc"

echo "== --policy all: kill -9 at any moment leaves the old set or the new one, whole"
for delay in 0.1 0.3 0.5 0.8 1.1 1.4 1.8 2.3 3.0; do
  "$exe" --log-level warn render --cells 8 --images 6 --policy all --out set >/dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
  rows=$(complete_set set) || { fail "killed after ${delay}s: the set is not whole"; ls -A set; }
  case "$rows" in 2 | 6) ;; *) fail "killed after ${delay}s: the set holds $rows images each" ;; esac
  run --images 2 --policy all --out set >after.txt 2>&1 ||
    fail "--policy all after the kill at ${delay}s: $(cat after.txt)"
  leftovers=$(ls -d set.partial-* set.lock 2>/dev/null)
  [ -z "$leftovers" ] || fail "left after the kill at ${delay}s and a new run: $leftovers"
done

echo "== --policy all: a task that fails leaves the old set and nothing beside"
run --images 4 --policy all --out set --dump-subimages dump >out.txt 2>&1
rc=$?
[ $rc -eq 3 ] || fail "--policy all, failed task: exit $rc, expected 3: $(cat out.txt)"
[ "$(complete_set set)" = 2 ] || fail "--policy all, failed task: the set changed"
leftovers=$(ls -d set.partial-* set.lock 2>/dev/null)
[ -z "$leftovers" ] || fail "left after --policy all's failed task: $leftovers"

echo "output_safety: $failures failures"
[ $failures -eq 0 ]
