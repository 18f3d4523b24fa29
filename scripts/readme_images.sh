#!/usr/bin/env bash
# Regenerates the README's pictures from the bundled sample capture:
#   docs/coverage_sphere.png  the studio's 3D view of the model built from samples/box_orbit with
#                             the quality report's coverage sphere on (1000x750 window, tabs
#                             hidden, the reset view zoomed out to 0.8 so the sphere fits)
# The model is left in out/readme/box.agm. Needs the command line tool and the studio built
# (scripts/build.sh) and xvfb-run.
#
#   scripts/readme_images.sh [BUILD_DIR]     (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
# A fixed path: the studio's status bar shows it in the picture.
MODEL=out/readme/box.agm
mkdir -p out/readme

"$BUILD/bin/aerograsp" -q build samples/box_orbit -o "$MODEL"
mkdir -p docs
xvfb-run -a -s "-screen 0 1600x1200x24" "$BUILD/bin/aerograsp-studio" \
  --screenshot docs/coverage_sphere.png --show-coverage --view-only --size 1000x750 --zoom 0.8 \
  "$MODEL"
