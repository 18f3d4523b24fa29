#!/usr/bin/env bash
# Installs every build and test dependency of aerograsp from Debian's archive.
# Idempotent: when everything is present it prints nothing and returns at once.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config
  clang libclang-rt-14-dev clang-format clang-tidy
  libopencv-dev libopencv-contrib-dev
  libceres-dev libeigen3-dev libgoogle-glog-dev libgflags-dev
  libvtk9-dev libvtk9-qt-dev qtbase5-dev libqt5opengl5-dev
  nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev
  libsqlite3-dev libyaml-cpp-dev colmap
  librosbag-storage-dev libsensor-msgs-dev libroscpp-core-dev
  pybind11-dev python3-dev python3-numpy python3-pytest
  xvfb xauth mesa-utils libgl1-mesa-dri
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
