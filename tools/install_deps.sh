#!/usr/bin/env bash
# Installs the Debian 12 packages cinesched builds with, if any is missing.
# Prints one line per action; apt's own output goes to a log file that the
# messages name, and on failure the log's tail is shown.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# openimageio-tools: Debian's OpenImageIO CMake config checks that its tool
# binaries (/usr/bin/iconvert, ...) exist, and --no-install-recommends leaves
# them out. The last line is the Python module (python/, built unless
# -DCINESCHED_BUILD_PYTHON=OFF) and the study's plots (tools/study_plots.py,
# matplotlib) and the tests of the JSON schemas (docs/schema/, jsonschema), for
# Debian's /usr/bin/python3. dpkg-dev:
# tools/sanitizers/tsan_tbb.sh unpacks oneTBB's Debian source with it.
# chromium: the test that opens every database's viewer in a real browser
# (tests/viewer_browser_test.py, headless).
# libdeflate-dev: the PNG encoder (found through pkg-config); pngcheck: the tests
# check every PNG with it. libssl-dev: libcrypto's SHA-256 (a mesh file's resume key).
packages=(cmake ninja-build g++ dpkg-dev libopenmpi-dev openmpi-bin libtbb-dev libembree-dev
          libopenimageio-dev openimageio-tools libspdlog-dev libfmt-dev libgtest-dev
          libbenchmark-dev libcli11-dev nlohmann-json3-dev libassimp-dev libdeflate-dev pkg-config pngcheck
          libssl-dev python3-dev pybind11-dev python3-numpy python3-mpi4py python3-matplotlib
          python3-jsonschema chromium)
say() { echo "install_deps: $*"; }

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  say "all ${#packages[@]} packages present"
  exit 0
fi
say "missing ${#missing[@]} of ${#packages[@]} packages: ${missing[*]}"

build="${BUILD_DIR:-$root/build}"
mkdir -p "$build"
log="$build/install_deps.log"
: >"$log"
sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { say "not root and no sudo: run as root"; exit 1; }
  sudo=(sudo)
fi
# Runs one apt step with its output in the log; on failure shows the tail.
step() {
  local what="$1"; shift
  say "$what (apt's output: $log)"
  if ! "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive "$@" >>"$log" 2>&1; then
    say "FAILED: $what; the last lines of $log:"
    tail -n 25 "$log" | sed 's/^/    /'
    exit 1
  fi
}
step "updating the package lists" apt-get update
step "installing ${missing[*]}" apt-get install -y --no-install-recommends "${missing[@]}"
say "installed ${#missing[@]} packages"
