#!/usr/bin/env bash
# Proves the README's two set-up commands on a fresh Debian 12 machine: builds
# a clean Debian 12 root with mmdebstrap (none of cinesched's dependencies in
# it), copies a clean clone of this repository's HEAD in, and runs each README
# command in a root of its own (tools/demo.sh, then tools/test.sh), printing
# each one's result. Needs root (chroot, bind mounts) and Debian's package
# mirror; takes about 20 minutes on 2 cores.
#
#   sudo tools/fresh_machine_check.sh [WORKDIR]   (default: a new /var/tmp/cinesched-fresh.XXXXXX)
#   sudo ONLY=test tools/fresh_machine_check.sh   (one of the two commands)
#
# Each command's whole output is kept in WORKDIR/<command>.log. The script
# removes only the roots it made; WORKDIR itself is kept with the logs.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
say() { echo "fresh_machine_check: $*"; }
[ "$(id -u)" -eq 0 ] || { say "needs root (chroot and bind mounts): run it with sudo"; exit 2; }

if ! command -v mmdebstrap >/dev/null; then
  say "installing mmdebstrap (apt's output: /var/tmp/cinesched-mmdebstrap-install.log)"
  { apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y mmdebstrap; } \
    >/var/tmp/cinesched-mmdebstrap-install.log 2>&1 ||
    { tail -n 20 /var/tmp/cinesched-mmdebstrap-install.log; exit 1; }
fi

work="${1:-$(mktemp -d /var/tmp/cinesched-fresh.XXXXXX)}"
mkdir -p "$work"
work="$(cd "$work" && pwd)"
tarball="$work/bookworm.tar"
if [ ! -f "$tarball" ]; then
  say "building a clean Debian 12 root ($tarball)"
  mmdebstrap --variant=apt bookworm "$tarball" >"$work/mmdebstrap.log" 2>&1 ||
    { tail -n 20 "$work/mmdebstrap.log"; exit 1; }
fi

mounted=()
made=()
cleanup() {
  for ((k = ${#mounted[@]} - 1; k >= 0; k--)); do umount -l "${mounted[k]}" 2>/dev/null || true; done
  mounted=()
  for d in "${made[@]}"; do rm -rf --one-file-system "$d"; done
  made=()
}
trap cleanup EXIT

# run_fresh NAME COMMAND: COMMAND from the clone's top folder, in a new root.
run_fresh() {
  local name="$1" cmd="$2" chroot_dir="$work/root-$1"
  [ -e "$chroot_dir" ] && { say "$chroot_dir exists: not mine to replace"; exit 2; }
  mkdir "$chroot_dir"
  made+=("$chroot_dir")
  tar -C "$chroot_dir" -xf "$tarball"
  cp /etc/resolv.conf "$chroot_dir/etc/resolv.conf"
  # A Debian install has /etc/hosts; mmdebstrap's root has none, and there
  # every MPI_Init asks DNS for "localhost" and waits 5 s for its timeout.
  [ -e "$chroot_dir/etc/hosts" ] || printf '127.0.0.1\tlocalhost\n::1\t\tlocalhost ip6-localhost ip6-loopback\n' >"$chroot_dir/etc/hosts"
  for m in proc sys dev dev/shm; do
    mount --bind "/$m" "$chroot_dir/$m"
    mounted+=("$chroot_dir/$m")
  done
  git clone -q "$root" "$chroot_dir/src"
  say "$name: running '$cmd' in a clean Debian 12 root (log: $work/$name.log)"
  local start=$SECONDS rc=0
  chroot "$chroot_dir" /usr/bin/env -i HOME=/root PATH=/usr/sbin:/usr/bin:/sbin:/bin \
    /bin/bash -c "cd /src && $cmd" >"$work/$name.log" 2>&1 || rc=$?
  if [ $rc -eq 0 ]; then
    say "$name: PASSED in $((SECONDS - start)) s; its last lines:"
  else
    say "$name: FAILED (exit $rc) after $((SECONDS - start)) s; its last lines:"
  fi
  tail -n 15 "$work/$name.log" | sed 's/^/    /'
  cleanup
  return $rc
}

# ONLY=demo or ONLY=test runs that command alone (both by default).
status=0
case "${ONLY:-}" in
  "" | demo | test) ;;
  *) say "ONLY='$ONLY': expected demo or test (or unset for both)"; exit 2 ;;
esac
[ "${ONLY:-demo}" = demo ] && { run_fresh demo tools/demo.sh || status=1; }
[ "${ONLY:-test}" = test ] && { run_fresh test tools/test.sh || status=1; }
which="${ONLY:+the README $ONLY command}"
[ $status -eq 0 ] && say "${which:-both README commands} passed on a fresh Debian 12 root" ||
  say "${which:-a README command} failed on a fresh Debian 12 root"
exit $status
