#!/usr/bin/env bash
# Installs the Debian 12 packages cinesched builds with, if any is missing.
set -euo pipefail
packages=(cmake ninja-build g++ libopenmpi-dev openmpi-bin libtbb-dev libembree-dev
          libopenimageio-dev libspdlog-dev libfmt-dev libgtest-dev libbenchmark-dev
          libcli11-dev nlohmann-json3-dev libassimp-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "installing: ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
