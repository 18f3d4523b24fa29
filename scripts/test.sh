#!/usr/bin/env bash
# Set-up, build, then every test under a virtual X server (the studio and VTK need one).
# Extra arguments go to ctest, e.g. `scripts/test.sh -R io_`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
cd build
exec xvfb-run -a -s "-screen 0 1600x1200x24" ctest --output-on-failure -j "${AEROGRASP_TEST_JOBS:-2}" "$@"
