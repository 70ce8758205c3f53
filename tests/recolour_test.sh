#!/usr/bin/env bash
# cinesched recolour: an explorable database recoloured looks like the static
# database of the same job and colouring (within what the headlight shading
# changes at grazing angles), a wrong map does not, and bad input exits 2
# with nothing written.
#   recolour_test.sh CINESCHED IDIFF WORKDIR MPIEXEC... (mpiexec with its flags, -n last)
set -euo pipefail
cinesched=$1 idiff=$2 work=$3
shift 3
mpiexec=("$@")
rm -rf "$work"
mkdir -p "$work"
job=(--workload isosurface --images 6 --resolution 96x96 --cells 16 --policy no-gather)
"${mpiexec[@]}" 2 "$cinesched" render "${job[@]}" --type explorable --out "$work/ex.cdb"
"${mpiexec[@]}" 2 "$cinesched" render "${job[@]}" --colour-map inferno \
  --scalar-range 0.05,0.9 --out "$work/static.cdb"
"$cinesched" recolour "$work/ex.cdb" --colour-map inferno --scalar-range 0.05,0.9 \
  --out "$work/recoloured.cdb"
"$cinesched" recolour "$work/ex.cdb" --colour-map cool-warm --scalar-range 0.05,0.9 \
  --out "$work/wrong.cdb"
compare() {  # 0 if alike: idiff exits 0 (pass) or 1 (warn, within -failpercent)
  local rc=0
  "$idiff" -fail 0.15 -failpercent 1 "$1" "$2" >/dev/null || rc=$?
  [ "$rc" -le 1 ]
}
for f in "$work"/static.cdb/image_*.png; do
  name=$(basename "$f")
  compare "$f" "$work/recoloured.cdb/$name" || { echo "FAIL: $name differs from the static render"; exit 1; }
  if compare "$f" "$work/wrong.cdb/$name"; then
    echo "FAIL: $name under another map passes the comparison: it proves nothing"; exit 1
  fi
done
grep -q '"colour_map": "inferno"' "$work/recoloured.cdb/recolour.json"
# A relative --out with no directory part: the working directory's.
(cd "$work" && "$cinesched" recolour ex.cdb --out relative.cdb >/dev/null) ||
  { echo "FAIL: recolour --out relative.cdb"; exit 1; }
[ -f "$work/relative.cdb/data.csv" ] || { echo "FAIL: relative.cdb has no data.csv"; exit 1; }
[ -f "$work/recoloured.cdb/index.html" ]
# Bad input: a static database, an --out inside the source, a bad range.
expect_2() {
  local rc=0
  "$cinesched" "$@" >"$work/out.txt" 2>&1 || rc=$?
  [ "$rc" -eq 2 ] || { echo "FAIL: exit $rc for: $*"; cat "$work/out.txt"; exit 1; }
}
expect_2 recolour "$work/static.cdb" --out "$work/never.cdb"
grep -q "only explorable databases" "$work/out.txt"
[ ! -e "$work/never.cdb" ]
expect_2 recolour "$work/ex.cdb" --out "$work/ex.cdb/inside"
expect_2 recolour "$work/ex.cdb" --scalar-range 1,0 --out "$work/never.cdb"
grep -q -- "--scalar-range" "$work/out.txt"
mkdir -p "$work/users" && echo keep >"$work/users/notes.txt"
expect_2 recolour "$work/ex.cdb" --out "$work/users"
[ "$(cat "$work/users/notes.txt")" = keep ]
echo "recolour: 6 images alike, a wrong map caught, bad input refused"
