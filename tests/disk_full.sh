#!/usr/bin/env bash
# A full disk at any point of a run (issue: reliability). Usage:
#   disk_full.sh CINESCHED WORKDIR MPIEXEC [MPIEXEC FLAGS...] NP_FLAG
# On a 3 MiB tmpfs, with a database already there, the disk is filled up to a few KiB
# before a run on 2 ranks: the run ends promptly (never a hang), exits 0 if it fitted or 3
# (2 when not even the lock file fits, found before anything is written) with the system's
# reason, and leaves the old database or the new one, whole, with no staging directory and
# no lock file beside it. The same for --policy all's database of databases.
# Mounting needs root (as the tests run here); elsewhere the test is skipped (exit 77).
set -u
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe="$1"
work="$2"
shift 2
mpiexec=("$@")
if [ "$(id -u)" != 0 ]; then
  echo "SKIP: mounting a small tmpfs needs root"
  exit 77
fi
mkdir -p "$work" && cd "$work" || exit 1
small="$work/small"
umount "$small" 2>/dev/null
rm -rf "$small" && mkdir -p "$small"
if ! mount -t tmpfs -o size=3m tmpfs "$small"; then
  echo "SKIP: cannot mount a tmpfs here"
  exit 77
fi
trap 'cd / && umount "$small"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
render() { timeout 120 "${mpiexec[@]}" 2 "$exe" --log-level warn render --cells 16 "$@"; }

. "$here/database_checks.sh"

# Fills the tmpfs until `$1` KiB are left.
fill_leaving() {
  rm -f "$small/filler"
  local avail
  avail=$(df --output=avail -k "$small" | tail -1)
  [ "$avail" -gt "$1" ] && dd if=/dev/zero of="$small/filler" bs=1k count=$((avail - $1)) 2>/dev/null
  sync
}
# Checks one run's outcome: exit code $1, output file $2, what `check` ($3) prints of
# the output ($4), the counts it may hold ($5 $6).
judge() {
  local rc="$1" log="$2" check="$3" out="$4" old="$5" new="$6" label="$7" count
  case "$rc" in
    0) ;;
    2) grep -q "cannot write the lock file" "$log" || fail "$label: exit 2: $(cat "$log")" ;;
    3) grep -q "No space left on device" "$log" || fail "$label: exit 3 without the reason: $(cat "$log")" ;;
    124) fail "$label: still running after 120 s (a hang)" ;;
    *) fail "$label: exit $rc: $(cat "$log")" ;;
  esac
  count=$($check "$out") || { fail "$label: $out is not whole"; ls -A "$out"; }
  [ "$count" = "$old" ] || [ "$count" = "$new" ] || fail "$label: $out holds $count images"
  [ "$rc" != 0 ] || [ "$count" = "$new" ] || fail "$label: exit 0 but the old database"
  local left
  left=$(ls -d "$out".partial-* "$out".lock 2>/dev/null)
  [ -z "$left" ] || fail "$label: left behind: $left"
  echo "$label: exit $rc, $count images"
}

echo "== one policy's database, the disk full up to a few KiB"
# 0 KiB: not even the lock file; 4: the lock, not the staging directory's marker; more:
# a part of the images, or data.csv, or the manifest, or all of it.
for free in 0 4 8 20 64 160; do
  rm -rf "$small"/* && render --images 4 --resolution 64x64 --out "$small/db.cdb" >seed.txt 2>&1 ||
    { fail "seeding: $(cat seed.txt)"; continue; }
  fill_leaving "$free"
  render --images 8 --resolution 64x64 --out "$small/db.cdb" >run.txt 2>&1
  judge $? run.txt complete_database "$small/db.cdb" 4 8 "one policy, $free KiB free"
done

echo "== --policy all's database, the disk full up to a few KiB"
for free in 0 4 8 32 96 256 1024; do
  rm -rf "$small"/* && render --policy all --images 2 --resolution 32x32 --out "$small/set" \
    >seed.txt 2>&1 || { fail "seeding the set: $(cat seed.txt)"; continue; }
  fill_leaving "$free"
  render --policy all --images 4 --resolution 32x32 --out "$small/set" >run.txt 2>&1
  judge $? run.txt complete_set "$small/set" 2 4 "--policy all, $free KiB free"
done

echo "disk_full: $failures failures"
[ $failures -eq 0 ]
