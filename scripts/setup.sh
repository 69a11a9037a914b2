#!/usr/bin/env bash
# Installs eyeray's Debian 12 build dependencies (as root, via apt-get) and builds it in build/.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake g++ make pkgconf
  libeigen3-dev nlohmann-json3-dev libcli11-dev libpng-dev
  libembree-dev libtbb-dev libopenexr-dev
  libgtest-dev libbenchmark-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-calib3d-dev
  libassimp-dev
  parallel
  slurm-wlm munge
  python3 python3-dev python3-numpy python3-pytest pybind11-dev
  clang libclang-rt-14-dev  # the sanitizer and fuzz build (scripts/sanitize.sh)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: missing packages and not root; install them: apt-get install ${missing[*]}" >&2
    exit 1
  fi
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
fi

cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"
