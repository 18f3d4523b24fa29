#!/usr/bin/env bash
# The main job on the bundled sample capture: set-up, build, then aerograsp on samples/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh >/dev/null
BIN=build/bin/aerograsp
OUT=${AEROGRASP_DEMO_OUT:-out/demo}
mkdir -p "$OUT"
echo "== calibration of the sample capture"
"$BIN" calib samples/box_orbit
