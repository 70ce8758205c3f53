#!/usr/bin/env bash
# A Session host killed within a step, and the run restarted from its
# checkpoint (the CinemaSink's time_steps layout). Usage:
#   sink_killed_step.sh SINK_BENCH WORKDIR MPIEXEC [MPIEXEC FLAGS...]
# - killed (SIGKILL on rank 0 once its CinemaSink wrote an image of cycle
#   4): data.csv is the database of cycle 3, every row's file exists, and
#   the killed step's files are there, named by no row;
# - restarted at cycle 2 for 2 steps: the killed step's files are gone,
#   data.csv holds cycles 0-3, a file for every row and a row for every file;
# - restarted at cycle 4 for 4 steps: cycles 0-7, files and rows alike.
set -u
bench="$1"
work="$2"
shift 2
mpiexec=("$@")
rm -rf "$work" && mkdir -p "$work" || exit 1
db="$work/killed.cdb"
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
run() { "${mpiexec[@]}" 2 "$bench" --out "$db" --views 4 --size 16 "$@"; }

cycles() { tail -n +2 "$db/data.csv" | cut -d, -f2 | uniq | tr '\n' ' '; }
named() { tail -n +2 "$db/data.csv" | cut -d, -f6 | sort; }
present() { (cd "$db" && find images -type f | sort); }

run --steps 8 --kill-at-cycle 4 >/dev/null 2>&1 && fail "the run to be killed exited 0"
[ "$(cycles)" = "0 1 2 3 " ] || fail "after the kill data.csv has cycles '$(cycles)', not 0-3"
missing=$(comm -23 <(named) <(present))
[ -z "$missing" ] || fail "after the kill data.csv names missing files: $missing"
orphans=$(comm -13 <(named) <(present))
echo "$orphans" | grep -q cycle_000000000004_ ||
  fail "the kill left no file of cycle 4 (the test did not kill within the step): '$orphans'"

# From the checkpoint at cycle 2: cycles 2 and 3 written again, the killed
# step's files (named by no row) removed.
run --steps 2 --first-cycle 2 --restart-cycle 2 || fail "the run restarted at cycle 2 failed"
[ "$(cycles)" = "0 1 2 3 " ] || fail "after the restart at 2 data.csv has cycles '$(cycles)'"
[ "$(named)" = "$(present)" ] || fail "after the restart at 2 files and rows differ:
$(diff <(named) <(present))"

run --steps 4 --first-cycle 4 --restart-cycle 4 || fail "the run restarted at cycle 4 failed"
[ "$(cycles)" = "0 1 2 3 4 5 6 7 " ] || fail "after the restart data.csv has cycles '$(cycles)'"
[ "$(named)" = "$(present)" ] || fail "after the restart files and rows differ:
$(diff <(named) <(present))"
[ "$(named | wc -l)" = 32 ] || fail "$(named | wc -l) rows, not 32"

[ "$failures" = 0 ] && echo "sink_killed_step: all checks passed"
exit "$failures"
