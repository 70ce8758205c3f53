#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole ctest suite.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/install_deps.sh"
"$root/tools/build.sh"
. "$root/tools/env.sh"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure -j 2 --timeout 600

# Then a subset under the sanitizers that fits CI's time, built alone (the
# whole suite under each: tools/sanitize.sh; docs/RELIABILITY.md
# "Sanitizers" says what this covers and how long it takes). ASan+UBSan
# with leak checks: the runtime, the executor, composite, policies,
# session and database-directory tests, on 2 and 3 ranks; TSan: the
# runtime and executor tests. -O1 -g1 compiles in less than half the time
# of -O2 -g and keeps file:line in reports. SANITIZE=0 leaves it out.
if [ "${SANITIZE:-1}" != 0 ]; then
  cd "$root"
  export OPT="-O1 -g1"
  TARGETS="runtime_test database_directory_test executor_test executor_failure composite_test
           policies_test session_test sanitizer_canary" \
    tools/sanitize.sh address,undefined \
    '^((Plan|MemoryBudget|Scheduler|DatabaseDirectory|PathWithin)\.|(executor|composite)_test_np[23]$|(session|policies)_test_np2$|executor_failure_np2$|sanitizer_canary_leak_np2$)'
  TARGETS="runtime_test executor_test sanitizer_canary" tools/sanitize.sh thread \
    '^((Plan|MemoryBudget|Scheduler)\.|executor_test_np[23]$|sanitizer_canary_race_np2$)'
fi
