#!/usr/bin/env bash
# What the library's headers cost a host's compile (docs/PERFORMANCE.md,
# "Compile cost of the public headers").
#   bench/header_cost.sh <include-dir> <program.cpp> [repeats]
# <include-dir> holds cinesched/ (an installed prefix's include/);
# <program.cpp> is a host, e.g. docs/API.md's minimal program
# (build/tests/api_minimal.cpp). For -O0 and -O2 it compiles (-c, to an
# object file) the program, the program's includes alone, and the same
# includes with <cinesched/cinesched.hpp> replaced by the standard headers
# the program needs; prints the median wall seconds and peak resident MiB
# of each, and how many headers each opened (-H), of them how many of
# cinesched. The headers' cost is "includes" minus "without cinesched".
# Run under `flock -x /work/cpu.lock` so that nothing else compiles.
set -euo pipefail
inc=$(realpath "$1")
program=$(realpath "$2")
repeats=${3:-5}
cxx=${CXX:-c++}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The program's #include lines alone, and without cinesched.
grep '^#include' "$program" > "$work/includes.cpp"
echo 'int main() { return 0; }' >> "$work/includes.cpp"
sed 's|^#include <cinesched/cinesched.hpp>|#include <memory>|' "$work/includes.cpp" \
  > "$work/without.cpp"
cp "$program" "$work/program.cpp"

# HEADER_COST_FLAGS: more flags, e.g. the include directory of an older layout.
flags=(-std=c++20 $(mpicxx --showme:compile) -I"$inc" ${HEADER_COST_FLAGS:-})
# median of the repeats' "seconds MiB"
measure() {
  local opt=$1 file=$2
  for _ in $(seq "$repeats"); do
    /usr/bin/time -f '%e %M' "$cxx" "${flags[@]}" "$opt" -c "$file" -o "$work/out.o" \
      2>&1 >/dev/null | tail -1
  done | sort -n | awk -v n="$repeats" '{s[NR]=$1; m[NR]=$2} END {i=int((n+1)/2); printf "%.2f s %4.0f MiB", s[i], m[i]/1024}'
}
headers() {
  "$cxx" "${flags[@]}" -H -fsyntax-only "$1" 2>&1 | grep -E '^\.+ ' > "$work/h" || true
  printf '%4d headers, %3d of cinesched' "$(sort -u "$work/h" | wc -l)" \
    "$(grep -c '/cinesched/' "$work/h" || true)"
}
echo "compiler: $("$cxx" --version | head -1); $repeats repeats, median"
for opt in -O0 -O2; do
  for which in program includes without; do
    printf '%-4s %-9s %s  %s\n' "$opt" "$which" "$(measure "$opt" "$work/$which.cpp")" \
      "$(headers "$work/$which.cpp")"
  done
done
