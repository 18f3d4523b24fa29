#!/usr/bin/env bash
# End-to-end: samples/box_orbit written as a ROS 2 bag (CompressedImage with the JPEG bytes as they
# are, plus CameraInfo; Python's sqlite3) builds the same model as the folder capture, with the
# calibration file and with the bag's CameraInfo; samples/box_approach as a bag detects the same
# poses as the folder, stamped with the bag's stamps; a bag without calibration writes nothing.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"

# write_bag DIR CAMERA_INFO(0|1) [CAPTURE]: the bag of CAPTURE (default samples/box_orbit) in DIR.
write_bag() {
  local info=()
  [ "$2" = 1 ] || info=(--no-camera-info)
  python3 tests/write_ros2_bag.py "${3:-samples/box_orbit}" "$1" "${info[@]}"
}

points() { "$BIN" --json info "$1" | python3 -c 'import json,sys; print(json.load(sys.stdin)["points"])'; }

# Named like the sample: the model (and its PLY comment) is named after the capture folder.
# One thread each: a multi-threaded build is not byte-for-byte repeatable, one thread is.
ONE=(--build.num_threads 1 --ba.num_threads 1)
write_bag "$TMP/info/box_orbit" 1
write_bag "$TMP/nocal/box_orbit" 0

"$BIN" -q build samples/box_orbit "${ONE[@]}" -o "$TMP/folder.agm"
"$BIN" -q export "$TMP/folder.agm" --ply "$TMP/folder.ply"

# The calibration file: the very same calibration, so the very same model.
"$BIN" -q build "$TMP/nocal/box_orbit" "${ONE[@]}" --capture.calibration "$PWD/samples/box_orbit/calibration.yaml" \
  -o "$TMP/bag_file.agm"
"$BIN" -q export "$TMP/bag_file.agm" --ply "$TMP/bag_file.ply"
[ "$(points "$TMP/bag_file.agm")" = "$(points "$TMP/folder.agm")" ] ||
  fail "point counts differ: bag $(points "$TMP/bag_file.agm"), folder $(points "$TMP/folder.agm")"
cmp -s "$TMP/bag_file.ply" "$TMP/folder.ply" || fail "the bag's PLY differs from the folder's"

# The CameraInfo topics: the calibration agrees to rounding, and the model is the same.
"$BIN" -q build "$TMP/info/box_orbit" "${ONE[@]}" -o "$TMP/bag_info.agm"
"$BIN" -q export "$TMP/bag_info.agm" --ply "$TMP/bag_info.ply"
cmp -s "$TMP/bag_info.ply" "$TMP/folder.ply" || fail "the bag's PLY (CameraInfo) differs from the folder's"

# The .db3 file alone is a capture too.
"$BIN" --json calib "$TMP/info/box_orbit/bag_0.db3" >"$TMP/calib.json"
python3 - "$TMP/calib.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
assert c["layout"] == "ros2-bag" and c["calibration_format"] == "camera-info", c
PY
[ "$(points "$TMP/bag_info.agm")" = "$(points "$TMP/folder.agm")" ] ||
  fail "point counts differ: bag (CameraInfo) $(points "$TMP/bag_info.agm"), folder $(points "$TMP/folder.agm")"

# Detect: the folder's poses from the bag, each line stamped with its left image's stamp.
write_bag "$TMP/approach/box_approach" 1 samples/box_approach
"$BIN" -q grasp add "$TMP/folder.agm" -o "$TMP/grasped.agm" --name top --position 0,0,0 \
  --approach 0,0,-1 --closing 1,0,0
"$BIN" -q detect "$TMP/grasped.agm" samples/box_approach -o "$TMP/folder.jsonl"
"$BIN" -q detect "$TMP/grasped.agm" "$TMP/approach/box_approach" -o "$TMP/bag.jsonl"
python3 - "$TMP/folder.jsonl" "$TMP/bag.jsonl" <<'PY'
import json, sys
folder = [json.loads(l) for l in open(sys.argv[1])]
bag = [json.loads(l) for l in open(sys.argv[2])]
assert len(folder) == len(bag) > 0, (len(folder), len(bag))
start = 1700000000 * 10**9
found = 0
worst = 0.0
for i, (a, b) in enumerate(zip(folder, bag)):
    assert a["found"] == b["found"], (i, a["frame"], b["frame"])
    stamp = start + i * 10**8
    assert b["frame"] == f"{stamp}.png", (i, b["frame"])
    if not a["found"]:
        continue
    found += 1
    worst = max(worst, max(abs(x - y) for r, s in zip(a["T_camera_object"], b["T_camera_object"])
                           for x, y in zip(r, s)))
    h = b["ros"]["pose"]["header"]["stamp"]
    assert h["sec"] * 10**9 + h["nanosec"] == stamp, (i, h)
assert found >= len(bag) // 2 and worst <= 1e-9, (found, len(bag), worst)
print(f"detect: {found} of {len(bag)} frames found in both, max pose diff {worst:.3g}")
PY

# No calibration: exit 1, the camera_info topics named, nothing written.
expect_rc 1 "$BIN" build "$TMP/nocal/box_orbit" -o "$TMP/none.agm"
expect_err "/stereo/left/camera_info is absent"
[ ! -e "$TMP/none.agm" ] || fail "a model was written for a bag without calibration"
# The calibration file is an input: -o onto it is refused before anything is read or written.
cp samples/box_orbit/calibration.yaml "$TMP/cal.yaml"
expect_rc 2 "$BIN" build "$TMP/nocal/box_orbit" --capture.calibration "$TMP/cal.yaml" -o "$TMP/cal.yaml"
expect_err "(--capture.calibration)"
cmp -s "$TMP/cal.yaml" samples/box_orbit/calibration.yaml || fail "the calibration file was changed"
echo "ros2_bag_cli_test: ok"
