#!/usr/bin/env bash
# Builds cinesched under a sanitizer and runs the suite (or a ctest -R subset).
#   tools/sanitize.sh address,undefined [REGEX]     tools/sanitize.sh thread [REGEX]
# JOBS=n builds and tests with n jobs (default: all cores to build, 2 tests).
# TARGETS="a b" builds only those targets (the tests a REGEX selects).
# OPT="-O1 -g1" sets the optimisation and debug flags (default "-O2 -g").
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
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="${OPT:--O2 -g} -DNDEBUG" \
  -DCINESCHED_SANITIZE="$kind" -DCINESCHED_BUILD_BENCH=OFF -DCINESCHED_BUILD_PYTHON=OFF \
  "${extra[@]}" >/dev/null
targets=()
for t in ${TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "${JOBS:-$(nproc)}" "${targets[@]}"
. "$root/tools/env.sh"
sup="$root/tools/sanitizers"
# LEAKS=0 turns leak checking off (it is on by default). The full unwinder
# (fast_unwind_on_malloc=0): the fast one stops at the first frame of a
# library built without frame pointers, often an Open MPI plugin that is
# unloaded before the report ("<unknown module>"), and no suppression can
# match what is left; the full one goes on to the frames of libmpi and the
# other libraries that tools/sanitizers/lsan.supp names.
# intercept_tls_get_addr=0: with GCC 12's runtime, LeakSanitizer's tracer
# thread faulted ("Tracer caught signal 11") at the exit of three MPI tests
# of the full suite (2026-12-18) while walking dynamic TLS it had tracked
# through __tls_get_addr; without that interception the leak checks run.
export ASAN_OPTIONS="detect_leaks=${LEAKS:-1}:fast_unwind_on_malloc=0:malloc_context_size=30:abort_on_error=1:strict_string_checks=1:intercept_tls_get_addr=0"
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
