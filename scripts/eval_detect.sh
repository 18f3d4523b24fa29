#!/usr/bin/env bash
# Accuracy of the online detector on larger rendered samples than its tests use, printed as a
# Markdown table (README, "Measured here").
#
# For each seed: a 96-frame `random` capture at 960x540 with 40 % of the views occluded (views
# 0.3-1.0 m away, some without the object), detected with the tests' ground-truth model
# (runtime_write_truth_model: three orbits of 8 frames, every descriptor kept) and scored against
# the capture's gt.json by `aerograsp detect --ground-truth`. Captures and the model are kept in
# WORKDIR and reused by later runs.
#
# Usage: scripts/eval_detect.sh [WORKDIR] [DETECT OPTIONS...]
#   env: AEROGRASP_BIN (the aerograsp program), AEROGRASP_TRUTH_TOOL (runtime_write_truth_model,
#   built with the tests), SEEDS (default "5 7 11 13 17 19 23").
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="${AEROGRASP_BIN:-$ROOT/build/bin/aerograsp}"
TRUTH_TOOL="${AEROGRASP_TRUTH_TOOL:-$ROOT/build/tests/runtime_write_truth_model}"
SEEDS="${SEEDS:-5 7 11 13 17 19 23}"
WORK="${1:-$(mktemp -d /tmp/aerograsp-eval-detect-XXXXXX)}"
shift $(( $# > 0 ? 1 : 0 ))
mkdir -p "$WORK"
[[ -x "$BIN" ]] || { echo "error: $BIN not built (set AEROGRASP_BIN)" >&2; exit 1; }
[[ -x "$TRUTH_TOOL" ]] || { echo "error: $TRUTH_TOOL not built (set AEROGRASP_TRUTH_TOOL)" >&2; exit 1; }

MODEL="$WORK/truth-orb.agm"
if [[ ! -f "$MODEL" ]]; then
  echo "writing the ground-truth model" >&2
  "$TRUTH_TOOL" "$MODEL" 960 540 8 orb+orb 0 >&2
fi
for seed in $SEEDS; do
  capture="$WORK/random-$seed"
  if [[ ! -f "$capture/gt.json" ]]; then
    echo "seed $seed: rendering the capture" >&2
    "$BIN" --quiet synth --kind random --seed "$seed" --frames 96 --size 960x540 \
      --synth.occluded_ratio 0.4 --force "$capture"
  fi
  echo "seed $seed: detecting" >&2
  "$BIN" --quiet --json detect "$MODEL" "$capture" -o "$WORK/detect-$seed.jsonl" \
    --ground-truth "$capture/gt.json" "$@" >"$WORK/score-$seed.json"
done

python3 - "$WORK" $SEEDS <<'PY'
import json, sys
work, seeds = sys.argv[1], sys.argv[2:]
print("| seed | clear found | occluded found | false detections | centre error median / max "
      "| rotation error median / max | poses > 20 mm or 5° off |")
print("|---|---|---|---|---|---|---|")
total = dict(clear=0, clear_found=0, occ=0, occ_found=0, absent=0, false=0, gross=0)
for seed in seeds:
    g = json.load(open(f"{work}/score-{seed}.json"))["models"][0]["ground_truth"]
    c, o = g["clear"], g["occluded"]
    print(f"| {seed} | {c['found']}/{c['frames']} | {o['found']}/{o['frames']} "
          f"| {g['false_detections']}/{g['frames_without_object']} "
          f"| {g['centre_error_mm']['median']:.2f} / {g['centre_error_mm']['max']:.1f} mm "
          f"| {g['rotation_error_deg']['median']:.2f} / {g['rotation_error_deg']['max']:.1f}° "
          f"| {g['poses_over_20mm_or_5deg']} |")
    for key, value in (("clear", c["frames"]), ("clear_found", c["found"]), ("occ", o["frames"]),
                       ("occ_found", o["found"]), ("absent", g["frames_without_object"]),
                       ("false", g["false_detections"]), ("gross", g["poses_over_20mm_or_5deg"])):
        total[key] += value
t = total
print(f"| all | {t['clear_found']}/{t['clear']} ({100 * t['clear_found'] / max(1, t['clear']):.1f} %) "
      f"| {t['occ_found']}/{t['occ']} ({100 * t['occ_found'] / max(1, t['occ']):.1f} %) "
      f"| {t['false']}/{t['absent']} | | | {t['gross']} |")
PY
