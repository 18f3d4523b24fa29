#!/usr/bin/env bash
# Regenerates the README's pictures from the bundled sample capture:
#   docs/coverage_sphere.png  the studio's 3D view of the model built from samples/box_orbit with
#                             the quality report's coverage sphere on (1000x750 window, tabs
#                             hidden, the reset view zoomed out to 0.8 so the sphere fits)
#   docs/studio.png           the whole window (1500x900) with that model and its best suggested
#                             grasp, on the Grasps tab
#   docs/precision.png        that model's points coloured by their position standard deviation
#                             (1000x700 window, tabs hidden)
# The models are left in out/readme/ (box.agm, box_grasp.agm). Needs the command line tool and the studio built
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

xvfb-run -a -s "-screen 0 1600x1200x24" "$BUILD/bin/aerograsp-studio" \
  --screenshot docs/precision.png --coloring precision --view-only --size 1000x700 "$MODEL"

GRASPED=out/readme/box_grasp.agm
"$BUILD/bin/aerograsp" -q grasp suggest "$MODEL" --top 1 --write -o "$GRASPED"
xvfb-run -a -s "-screen 0 1600x1200x24" "$BUILD/bin/aerograsp-studio" \
  --screenshot docs/studio.png --size 1500x900 "$GRASPED"
