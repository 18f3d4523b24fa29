#!/usr/bin/env bash
# Benchmark of the online detector: ORB and FAST+SIFT at 640x480 and 1280x720, whole frame and
# with the moving window, against the floor of extracting the features alone, printed as the
# Markdown tables of `aerograsp bench detect`.
#
# For each case: render a `model` orbit and build its model with that feature type, render an
# `approach` capture (the drone closing in from 1.0 to 0.3 m) at the same size, and time the
# detector over it. Captures and models are kept in WORKDIR and reused by later runs.
#
# With LIVE=1: the issue's three live cases (ORB 640x480, ORB 1280x720, FAST+SIFT 1280x720) with
# `bench detect --live`, the streaming detector against the one-frame loop in the same run.
#
# Usage: scripts/bench_detect.sh [WORKDIR]   (env: AEROGRASP_BIN, REPEATS, LIVE)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="${AEROGRASP_BIN:-$ROOT/build/bin/aerograsp}"
REPEATS="${REPEATS:-3}"
WORK="${1:-$(mktemp -d /tmp/aerograsp-bench-detect-XXXXXX)}"
mkdir -p "$WORK"
[[ -x "$BIN" ]] || { echo "error: $BIN not built (set AEROGRASP_BIN)" >&2; exit 1; }

# NAME SIZE FEATURES [ORBIT_SIZE [DETECT OPTIONS...]]: the model is built from an orbit of
# ORBIT_SIZE (default SIZE); the options go to `bench detect`.
run_case() {
  local name="$1" size="$2" features="$3" orbit_size="${4:-$2}"
  shift $(( $# < 4 ? $# : 4 ))
  local dir="$WORK/$name"
  mkdir -p "$dir"
  if [[ ! -f "$dir/orbit/gt.json" ]]; then
    echo "$name: rendering the modeling orbit ($orbit_size)" >&2
    "$BIN" --quiet synth --kind model --frames 36 --size "$orbit_size" --force "$dir/orbit"
  fi
  if [[ ! -f "$dir/model.agm" ]]; then
    echo "$name: building the $features model" >&2
    "$BIN" --quiet build "$dir/orbit" -o "$dir/model.agm" --features.type "$features"
  fi
  if [[ ! -f "$dir/approach/gt.json" ]]; then
    echo "$name: rendering the approach capture ($size)" >&2
    "$BIN" --quiet synth --kind approach --frames 30 --size "$size" --seed 4 --force "$dir/approach"
  fi
  echo "$name: timing the detector" >&2
  "$BIN" bench detect "$dir/model.agm" "$dir/approach" --repeats "$REPEATS" "$@"
}

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
if [[ -n "${LIVE:-}" ]]; then
  run_case orb-640x480 640x480 orb+orb 640x480 --live
  run_case orb-1280x720 1280x720 orb+orb 1280x720 --live
  run_case fast-sift-1280x720 1280x720 fast+sift 1280x720 --live
  exit 0
fi
run_case orb-640x480 640x480 orb+orb
run_case orb-1280x720 1280x720 orb+orb
# FAST is single-scale: at 640x480 the orbit holds too few FAST corners on the box for tracks of
# three frames, so that model comes from a 1280x720 orbit.
run_case fast-sift-640x480 640x480 fast+sift 1280x720
run_case fast-sift-1280x720 1280x720 fast+sift
# What the one-camera fallbacks cost (they run in the frames where the stereo pairs found nothing
# or little), right after the same case with them on.
run_case orb-640x480 640x480 orb+orb 640x480
run_case orb-640x480 640x480 orb+orb 640x480 --detect.left_only false --detect.right_only false
