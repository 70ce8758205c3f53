#!/usr/bin/env bash
# Builds cinesched under a sanitizer and runs the suite (or a ctest -R subset).
#   tools/sanitize.sh address,undefined [REGEX]     tools/sanitize.sh thread [REGEX]
# JOBS=n builds and tests with n jobs (default: all cores to build, 2 tests).
# Build directory: build-asan or build-tsan. Suppressions for what MPI, oneTBB
# and Embree do inside themselves are in tools/sanitizers/ (each says why).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
kind="${1:?usage: tools/sanitize.sh address,undefined|thread [ctest regex]}"
regex="${2:-}"
case "$kind" in
  thread) build="$root/build-tsan" ;;
  *) build="$root/build-asan" ;;
esac
extra=()
if [ "$kind" = thread ]; then
  # oneTBB built with TSan (tools/sanitizers/tsan_tbb.sh says why).
  tbb="$(JOBS="${JOBS:-}" "$root/tools/sanitizers/tsan_tbb.sh" "$build/tbb-tsan")"
  extra+=("-DTBB_DIR=$tbb/lib/cmake/TBB")
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCINESCHED_SANITIZE="$kind" -DCINESCHED_BUILD_BENCH=OFF -DCINESCHED_BUILD_PYTHON=OFF \
  "${extra[@]}" >/dev/null
cmake --build "$build" -j "${JOBS:-$(nproc)}"
. "$root/tools/env.sh"
sup="$root/tools/sanitizers"
# LEAKS=0 turns leak checking off (it is on by default). The full unwinder
# (fast_unwind_on_malloc=0): the fast one stops at the first frame of a
# library built without frame pointers, often an Open MPI plugin that is
# unloaded before the report ("<unknown module>"), and no suppression can
# match what is left; the full one goes on to the frames of libmpi and the
# other libraries that tools/sanitizers/lsan.supp names.
export ASAN_OPTIONS="detect_leaks=${LEAKS:-1}:fast_unwind_on_malloc=0:malloc_context_size=30:abort_on_error=1:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$sup/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TSAN_OPTIONS="suppressions=$sup/tsan.supp:halt_on_error=1:second_deadlock_stack=1"
cd "$build"
# Not meaningful under a sanitizer: FirstTouch measures glibc's heap (the
# sanitizer replaces the allocator), and the downstream projects are built
# without the sanitizer's flags, so they cannot link its instrumented libraries.
skip="FirstTouch|install_and_consume|example_heat_insitu"
if [ -n "$regex" ]; then
  ctest -j "${JOBS:-2}" --output-on-failure -R "$regex" -E "$skip"
else
  ctest -j "${JOBS:-2}" --output-on-failure -E "$skip"
fi
