#!/usr/bin/env bash
# `render --out` on a path the ranks do not share, and a launch through a
# hostfile. Usage:
#   shared_output.sh CINESCHED WORKDIR MPIEXEC [MPIEXEC FLAGS...]
# - each rank in a directory of its own (mpiexec -wdir per rank) and
#   --out /proc/self/cwd/out.cdb: every rank resolves the path in its own
#   directory, as ranks on different nodes resolve a node-local /tmp. The
#   run exits 2 before rendering, naming the path and why, and leaves no
#   database, staging directory or probe behind;
# - the same with every rank in one directory writes the database;
# - the hostfile recipe, `localhost slots=2` and mpiexec --hostfile, with
#   Open MPI's default binding (one core per rank), writes it too.
set -u
exe="$1"
work="$2"
shift 2
mpiexec=("$@")
rm -rf "$work" && mkdir -p "$work/rank0" "$work/rank1" "$work/shared" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
job=(render --images 4 --resolution 32x32 --cells 8 --policy no-gather --threads 1
     --out /proc/self/cwd/out.cdb)

out=$("${mpiexec[@]}" -n 1 -wdir "$work/rank0" "$exe" "${job[@]}" : \
      -n 1 -wdir "$work/rank1" "$exe" "${job[@]}" 2>&1)
rc=$?
[ "$rc" = 2 ] || fail "ranks in different directories: exit $rc, not 2: $out"
echo "$out" | grep -q "'/proc/self/cwd/out.cdb" || fail "the refusal does not name the path: $out"
echo "$out" | grep -q "a file system all ranks see" || fail "the refusal does not say why: $out"
left=$(ls -A "$work/rank0" "$work/rank1" | grep -v ':$' | grep -v '^$')
[ -z "$left" ] || fail "the refused run left: $left"

"${mpiexec[@]}" -n 2 -wdir "$work/shared" "$exe" "${job[@]}" >/dev/null 2>&1 ||
  fail "ranks in one directory: the run failed"
[ -f "$work/shared/out.cdb/data.csv" ] || fail "ranks in one directory wrote no database"

echo "localhost slots=2" > "$work/hosts"
mpi=()  # the recipe as users run it: the hostfile's slots, Open MPI's own binding
for a in "${mpiexec[@]}"; do [ "$a" = --oversubscribe ] || mpi+=("$a"); done
env -u OMPI_MCA_hwloc_base_binding_policy -u OMPI_MCA_rmaps_base_oversubscribe \
  "${mpi[@]}" --hostfile "$work/hosts" -n 2 "$exe" render --images 4 --resolution 32x32 \
  --cells 8 --policy no-gather --out "$work/hostfile.cdb" >/dev/null 2>&1 ||
  fail "the hostfile launch failed"
[ "$(tail -n +2 "$work/hostfile.cdb/data.csv" | wc -l)" = 4 ] ||
  fail "the hostfile launch wrote no database of 4 images"

[ "$failures" = 0 ] && echo "shared_output: all checks passed"
exit "$failures"
