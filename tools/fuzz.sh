#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/) with clang in build-fuzz and runs
# each for ${FUZZ_SECONDS:-600} seconds, one after the other, single job.
#   tools/fuzz.sh [--merge] [TARGET...]
# TARGET: mesh measured_run replay value_parsers database_manifest (default: all).
# Each target runs over a fresh copy of its corpus (tests/fuzz/corpus/TARGET)
# in build-fuzz/fuzz/TARGET/corpus; the repository's corpus is never written,
# unless --merge: then the inputs of the run that reach code the committed
# corpus does not are added to it (libFuzzer -merge=1), for review before a
# commit (keep it to a few dozen small files). A crash, a sanitizer report, a
# leak or an input slower than ${FUZZ_TIMEOUT:-20} s stops that target and
# leaves the input in build-fuzz/fuzz/TARGET/artifacts.
# Environment: FUZZ_SECONDS, FUZZ_TIMEOUT, FUZZ_BUILD_JOBS (default 1),
# FUZZ_ARGS (more libFuzzer flags), BUILD_DIR (default build-fuzz).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$root/build-fuzz}"
seconds="${FUZZ_SECONDS:-600}"
merge=0
targets=()
for arg in "$@"; do
  case "$arg" in
    --merge) merge=1 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) targets+=("$arg") ;;
  esac
done
all=(mesh measured_run replay value_parsers database_manifest)
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
for t in "${targets[@]}"; do
  [ -d "$root/tests/fuzz/corpus/$t" ] || { echo "fuzz: unknown target '$t' (${all[*]})"; exit 2; }
done
say() { echo "fuzz: $*"; }

for tool in clang-14 clang++-14; do
  command -v "$tool" >/dev/null || { say "$tool missing: apt-get install -y clang-14 libclang-rt-14-dev"; exit 1; }
done
# -O1 -g without NDEBUG: assertions (nlohmann's among them) stay on.
CC=clang-14 CXX=clang++-14 cmake -S "$root" -B "$build" -G Ninja -DCINESCHED_FUZZ=ON \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCINESCHED_BUILD_BENCH=OFF -DCINESCHED_BUILD_PYTHON=OFF >/dev/null
say "building the fuzz targets in $build"
cmake --build "$build" --target fuzz_targets -j "${FUZZ_BUILD_JOBS:-1}"

# Not strict_string_checks (which tools/sanitize.sh uses): with it ASan
# reports Assimp's OBJ parser calling strtol on a line it did not terminate
# (tests/fuzz/corpus/mesh/found_obj_strtol_unterminated.obj), though the
# number ends inside the buffer; a read past its end is reported either way.
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# Leaks stay on (libFuzzer checks every input); lsan.supp says what is left out.
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0}"
failed=0
summary=()
for t in "${targets[@]}"; do
  work="$build/fuzz/$t"
  rm -rf "$work/corpus" "$work/artifacts" "$work/tmp"
  mkdir -p "$work/corpus" "$work/artifacts" "$work/tmp"
  cp "$root/tests/fuzz/corpus/$t/"* "$work/corpus/"
  seeds=$(ls "$work/corpus" | wc -l)
  log="$work/fuzz.log"
  say "$t: ${seconds} s over a copy of its $seeds seed inputs (log: $log)"
  # A dictionary of the format's keywords (tests/fuzz/*.dict), and room for
  # inputs larger than the seeds (libFuzzer's default limit is the largest).
  case "$t" in
    mesh) flags=(-dict="$root/tests/fuzz/mesh.dict" -max_len=4096) ;;
    measured_run|replay) flags=(-dict="$root/tests/fuzz/measured_run.dict" -max_len=16384) ;;
    database_manifest) flags=(-dict="$root/tests/fuzz/measured_run.dict" -max_len=1024) ;;
    *) flags=(-max_len=512) ;;
  esac
  rc=0
  # TMPDIR: the mesh and manifest targets' input files live there.
  (cd "$work" && TMPDIR="$work/tmp" "$build/tests/fuzz/${t}_fuzz" \
     -max_total_time="$seconds" -timeout="${FUZZ_TIMEOUT:-20}" -print_final_stats=1 \
     -artifact_prefix="$work/artifacts/" "${flags[@]}" ${FUZZ_ARGS:-} "$work/corpus") >"$log" 2>&1 || rc=$?
  stat() { sed -n "s/^stat::$1: *//p" "$log" | tail -n 1; }
  execs=$(stat number_of_executed_units)
  per_sec=$(stat average_exec_per_sec)
  # The last status line: "#N  DONE  cov: C ft: F corp: U/S ..." (or the one before a crash).
  status=$(grep -E '^#[0-9]+' "$log" | tail -n 1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$status")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$status")
  corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9A-Za-z]*\).*/\1/p' <<<"$status")
  crashes=$(find "$work/artifacts" -type f | wc -l)
  line="$t: ${execs:-?} executions, ${per_sec:-?} exec/s, cov ${cov:-?}, ft ${ft:-?}, corpus ${corp:-?} (inputs/bytes), $crashes crashes"
  if [ "$rc" -ne 0 ] || [ "$crashes" -ne 0 ]; then
    failed=1
    line+=" (exit $rc): $(find "$work/artifacts" -type f | tr '\n' ' ')"
    grep -m 3 -E 'ERROR: |FUZZ_CHECK|runtime error|uncaught|deadly signal' "$log" | sed 's/^/    /' || true
  fi
  say "$line"
  summary+=("$line")
  if [ "$merge" -eq 1 ] && [ "$crashes" -eq 0 ]; then
    before=$(ls "$root/tests/fuzz/corpus/$t" | wc -l)
    "$build/tests/fuzz/${t}_fuzz" -merge=1 "$root/tests/fuzz/corpus/$t" "$work/corpus" \
      >"$work/merge.log" 2>&1
    after=$(ls "$root/tests/fuzz/corpus/$t" | wc -l)
    say "$t: --merge added $((after - before)) inputs to tests/fuzz/corpus/$t" \
        "(now $after files, $(du -sb "$root/tests/fuzz/corpus/$t" | cut -f1) bytes): review them"
  fi
done
echo
say "summary ($(date -u +%Y-%m-%dT%H:%MZ), ${seconds} s per target):"
printf '  %s\n' "${summary[@]}"
exit "$failed"
