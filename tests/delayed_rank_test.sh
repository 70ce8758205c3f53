#!/usr/bin/env bash
# Every rank must agree on what it reads, even if one starts late and finds
# the file system changed. Usage:
#   delayed_rank_test.sh CINESCHED WORKDIR MPIEXEC [MPIEXEC FLAGS...]
# Rank 1 is held back 5 s (CINESCHED_TEST_DELAY, read by tools/main.cpp);
# 1.5 s after it is held, this script makes the change rank 0 did not see. A command that
# let each rank resolve its inputs alone would hang (rank 0 in a collective,
# rank 1 gone) or run on what only one rank saw; here each must end within
# its timeout, exit 2 on every rank, and name the problem.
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
# late CHANGE ARGS...: runs ARGS on 2 ranks, rank 1 late, CHANGE done meanwhile.
late() {
  local change=$1
  shift
  rm -f out.txt held
  CINESCHED_TEST_DELAY=1:5:held timeout 60 "${mpiexec[@]}" 2 "$exe" "$@" >out.txt 2>&1 &
  local pid=$!
  # Rank 1 makes `held` once past MPI_Init; rank 0 is then checking its
  # inputs, which takes well under the 1.5 s given here even under load.
  local waited=0
  while [ ! -e held ] && [ "$waited" -lt 600 ]; do
    sleep 0.1
    waited=$((waited + 1))
  done
  sleep 1.5
  eval "$change"
  local rc=0
  wait "$pid" || rc=$?
  [ "$rc" -ne 124 ] || fail "'$*' hung (killed after 60 s): $(cat out.txt)"
  echo "$rc"
}

# study --config quick: a directory `quick` appears (an --out of that name)
# before rank 1 resolves the name. The built-in config is meant on every
# rank; the run then stops at --out /etc on every rank alike.
rc=$(late "mkdir -p quick" study --config quick --out /etc --no-plots)
[ "$rc" -eq 2 ] || fail "study: exit $rc, expected 2: $(cat out.txt)"
grep -q -- "--out: '/etc' holds files this program did not write" out.txt ||
  fail "study: not the --out refusal: $(cat out.txt)"
rmdir quick

# A directory `quick` beforehand does not hide the built-in config either.
mkdir quick
rc=0
timeout 60 "${mpiexec[@]}" 2 "$exe" study --config quick --out /etc --no-plots >out.txt 2>&1 || rc=$?
[ "$rc" -eq 2 ] || fail "study with ./quick: exit $rc, expected 2: $(cat out.txt)"
grep -q -- "--out: '/etc'" out.txt || fail "study with ./quick: $(cat out.txt)"
rmdir quick

# render --costs FILE: the file appears after rank 0 checked it. Rank 0 stops
# at the flag; rank 1 must stop too rather than render alone.
rc=$(late "echo '{}' > late.json" render --images 2 --resolution 32x32 --cells 8 \
  --costs late.json --out db.cdb)
[ "$rc" -eq 2 ] || fail "render --costs: exit $rc, expected 2: $(cat out.txt)"
grep -q -- "--costs: File does not exist: late.json" out.txt ||
  fail "render --costs: not the flag's refusal: $(cat out.txt)"
[ ! -e db.cdb ] || fail "render --costs: wrote db.cdb"
rm -f late.json

# replay FILE: the trace vanishes after rank 0 checked it; rank 1 stops at
# the argument, and rank 0, which alone reads it, must not wait for rank 1.
echo '{"traceEvents": []}' >gone.json
rc=$(late "rm -f gone.json" replay gone.json)
[ "$rc" -eq 2 ] || fail "replay: exit $rc, expected 2: $(cat out.txt)"
grep -q "rank 1: input: File does not exist: gone.json" out.txt ||
  fail "replay: rank 1's refusal not named: $(cat out.txt)"
echo "delayed rank: every command ended on every rank with one answer"
