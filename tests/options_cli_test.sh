#!/usr/bin/env bash
# End-to-end: option and config errors. Every command exits 2 on a usage error (a bad or
# out-of-range option, an unknown config key, a config that is not one JSON object) before it
# reads any file, and 1 on a failed run; errors name the option as the user typed it.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"

MODEL="$TMP/none.agm"
CAPTURE="$TMP/no_capture"

# Out-of-range and unreadable options: 2 in detect as in build.
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.match_ratio 5
expect_err "detect.match_ratio"
expect_rc 2 "$BIN" bench detect "$MODEL" "$CAPTURE" --detect.match_ratio 5
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --features.max_features 3

# Integer options are read as integers, with the option's name and range.
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.max_features 1e12
expect_err "option detect.max_features: cannot read '1e12' as an integer (range [0, 2147483647])"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.max_features 1000000000000
expect_err "option detect.max_features: value 1000000000000 is outside [0, 2147483647]"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.stereo_ransac_iterations 1e12
expect_err "detect.stereo_ransac_iterations"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.stereo_ransac_iterations 5000000000
expect_err "detect.stereo_ransac_iterations: value 5000000000 is outside"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.max_features 2.5
expect_err "detect.max_features"
# In range for the option but too few for the extractor: still named as given.
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --detect.max_features 5
expect_err "detect.max_features must be 0 (the model's) or at least 10"
grep -qF "features.max_features" "$TMP/err" && fail "names features.max_features: $(cat "$TMP/err")"

# Config files: unknown keys, trailing text after the object, a missing file.
echo '{"detect": {"no_such_option": 1}}' >"$TMP/unknown.json"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --config "$TMP/unknown.json"
expect_err "unknown option 'detect.no_such_option'"
echo '{"detect": {"match_ratio": 0.8}} trailing' >"$TMP/trailing.json"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --config "$TMP/trailing.json"
expect_err "$TMP/trailing.json: not valid JSON"
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --config "$TMP/trailing.json"
expect_err "$TMP/trailing.json: not valid JSON"
echo '{"detect": {"max_features": 1e12}}' >"$TMP/float.json"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --config "$TMP/float.json"
expect_err "option 'detect.max_features'"
expect_rc 2 "$BIN" detect "$MODEL" "$CAPTURE" --config "$TMP/no_such.json"
expect_err "cannot open config file"

# An empty shortcut is refused, not taken as the default.
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --features ''
expect_err "--features: empty value"
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --ba ''
expect_err "--ba: empty value"

# A shortcut and its option's own flag together are refused; a shortcut's value is checked like
# the option's and reaches --write-config.
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --features orb+orb --features.type sift+sift
expect_err "--features and --features.type are given together"
expect_rc 2 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --ba sideways
expect_err "--ba: option ba.mode: 'sideways' is not one of stereo, left-only"
expect_rc 2 "$BIN" grasp suggest "$MODEL" --top 0
expect_err "--top: option grasp.top: value 0 is outside [1, 1000]"
# (The capture is missing: the run fails after the options are applied and written.)
expect_rc 1 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --features akaze+akaze --backend colmap \
  --write-config "$TMP/build.json"
python3 - "$TMP/build.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
assert c["features"]["type"] == "akaze+akaze" and c["build"]["backend"] == "colmap", c
PY
# synth's shortcuts are registered options too: the config has what was rendered.
"$BIN" -q synth "$TMP/synth_out" --kind turntable --object plainbox --frames 2 --size 160x100 \
  --seed 9 --write-config "$TMP/synth.json"
python3 - "$TMP/synth.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["synth"]
assert (s["kind"], s["object"], s["frames"], s["width"], s["height"], s["seed"]) == \
    ("turntable", "plainbox", 2, 160, 100, 9), s
PY
[ "$(ls "$TMP/synth_out/left" | wc -l)" = 2 ] || fail "synth did not render the 2 frames asked for"
expect_rc 2 "$BIN" synth "$TMP/synth_out" --size 320x20
expect_err "--size: '320x20' is not WIDTHxHEIGHT with each side in 32..8192 px"
expect_rc 2 "$BIN" synth "$TMP/synth_out" --kind orbit
expect_err "option synth.kind: 'orbit' is not one of model, random, approach, turntable"

# Good options with missing files are a failed run: 1.
expect_rc 1 "$BIN" detect "$MODEL" "$CAPTURE" --detect.max_features 500
expect_rc 1 "$BIN" build "$CAPTURE" -o "$TMP/x.agm" --features orb+orb
[ ! -e "$TMP/x.agm" ] || fail "a model was written"
echo "options_cli_test: ok"
