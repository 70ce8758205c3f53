#!/usr/bin/env bash
# Builds the installed oneTBB's own Debian source with ThreadSanitizer into
# PREFIX (default: build-tsan/tbb-tsan) and prints PREFIX. Does nothing if
# PREFIX already holds a build of the installed version.
#
# Why: Debian's libtbb.so.12 is not instrumented, so TSan does not see the
# atomics with which oneTBB hands a task from the thread that enqueues it to
# the worker that runs it, and reports every task body's first access as a
# race. Suppressing those (race:libtbb.so) would hide every race in code
# that runs on a oneTBB worker: nearly all of ours. With this build linked
# in, the hand-offs are seen and no oneTBB suppression is needed. Embree
# (not instrumented) loads the same libtbb.so.12 by its soname.
#
# The source comes through apt with a private source list and state
# directory (the machine's apt configuration is not touched). Uses JOBS.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
prefix="${1:-$root/build-tsan/tbb-tsan}"
# The source package and version of the installed libtbb-dev.
srcpkg="$(dpkg-query -W -f='${source:Package}' libtbb-dev)"
version="$(dpkg-query -W -f='${source:Version}' libtbb-dev)"
if [ -f "$prefix/version" ] && [ "$(cat "$prefix/version")" = "$version" ]; then
  echo "$prefix"
  exit 0
fi
work="$prefix.work"
rm -rf "$work" "$prefix"
mkdir -p "$work/lists/partial"
# The source list: the machine's own binary repositories as deb-src (a CI
# machine may reach Debian only through its own mirror), else Debian's.
apt-get indextargets --format '$(TARGET_OF) $(REPO_URI) $(RELEASE) $(COMPONENT)' 2>/dev/null |
  awk '$1 == "deb" && NF == 4 { print "deb-src " $2 " " $3 " " $4 }' | sort -u >"$work/sources.list"
if [ ! -s "$work/sources.list" ]; then
  . /etc/os-release
  for suite in "$VERSION_CODENAME" "$VERSION_CODENAME-updates"; do
    echo "deb-src http://deb.debian.org/debian $suite main"
  done >"$work/sources.list"
  echo "deb-src http://deb.debian.org/debian-security $VERSION_CODENAME-security main" \
    >>"$work/sources.list"
fi
apt=(apt-get -q -o "Dir::Etc::SourceList=$work/sources.list" -o Dir::Etc::SourceParts=/dev/null
     -o "Dir::State::Lists=$work/lists" -o Debug::NoLocking=1)
log="$work/log"
{
  "${apt[@]}" update
  (cd "$work" && "${apt[@]}" source "$srcpkg=$version")
} >"$log" 2>&1 || { tail -n 20 "$log" >&2; exit 1; }
src="$(find "$work" -maxdepth 1 -type d -name "$srcpkg-*" | head -n 1)"
# Only libtbb: tbbmalloc and tbbbind are not used here, nor are the tests.
cmake -S "$src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_INSTALL_PREFIX="$prefix" -DTBB_SANITIZE=thread -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF \
  -DTBB_STRICT=OFF -DTBBMALLOC_BUILD=OFF -DTBB_DISABLE_HWLOC_AUTOMATIC_SEARCH=ON >>"$log" 2>&1 ||
  { tail -n 20 "$log" >&2; exit 1; }
cmake --build "$work/build" -j "${JOBS:-$(nproc)}" >>"$log" 2>&1 || { tail -n 20 "$log" >&2; exit 1; }
cmake --install "$work/build" >>"$log" 2>&1 || { tail -n 20 "$log" >&2; exit 1; }
echo "$version" >"$prefix/version"
rm -rf "$work"
echo "$prefix"
