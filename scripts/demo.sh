#!/usr/bin/env bash
# The main job on the bundled sample capture: set-up, build, then
#   calib   what the sample capture holds,
#   build   a metric, grasp-ready feature model of the sample box (samples/box_orbit),
#   info    the model's summary, exports (PLY for MeshLab, COLMAP text model),
#   detect  the fresh model found in a second capture (samples/box_approach), scored against
#           that capture's ground truth.
# Outputs go to out/demo/ (or $AEROGRASP_DEMO_OUT).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh >/dev/null
BIN=build/bin/aerograsp
OUT=${AEROGRASP_DEMO_OUT:-out/demo}
mkdir -p "$OUT"

echo "== 1. the sample capture"
"$BIN" calib samples/box_orbit
echo
echo "== 2. build the model"
"$BIN" build samples/box_orbit -o "$OUT/box.agm"
echo
echo "== 3. the model"
"$BIN" info "$OUT/box.agm" | head -20
"$BIN" export "$OUT/box.agm" --ply "$OUT/box.ply" --colmap "$OUT/colmap"
echo
echo "== 4. detect it in a second capture"
"$BIN" detect "$OUT/box.agm" samples/box_approach -o "$OUT/detections.jsonl" \
  --annotate "$OUT/annotated" --ground-truth samples/box_approach/gt.json
echo
echo "outputs: $OUT/box.agm (model), $OUT/box.ply (points), $OUT/colmap/ (COLMAP text model),"
echo "         $OUT/detections.jsonl (one JSON line per frame), $OUT/annotated/ (Figure-6 style frames)"
