#!/usr/bin/env bash
# Configures (once) and builds aerograsp into build/ (Release, Ninja, ccache). Binaries: build/bin/.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build/build.ninja ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
fi
ninja -C build -j "${AEROGRASP_JOBS:-$(nproc)}"
