#!/usr/bin/env bash
# End-to-end: the rendered samples/box_orbit and samples/box_approach written as ROS 1 bags with
# the rosbag storage library (ros1_bag_from_capture; raw Image and LZ4-chunked CompressedImage,
# with CameraInfo or with --capture.calibration) build the same model as the folder capture
# (points and modeling poses within 1e-9) and detect the same poses; the detections' "ros" poses
# are the T_camera_object / T_camera_grasp numbers; bad bags exit 1 and write nothing.
# Usage: ros1_bag_cli_test.sh AEROGRASP ROS1_BAG_FROM_CAPTURE
set -euo pipefail
WRITE_BAG=$2
source "$(dirname "$0")/cli_test_lib.sh"

ONE=(--build.num_threads 1 --ba.num_threads 1)
mkdir -p "$TMP/raw" "$TMP/compressed" "$TMP/nocal" "$TMP/approach"
# Named like the sample's folder: the model is named after the capture folder.
"$WRITE_BAG" samples/box_orbit "$TMP/raw/box_orbit.bag"
"$WRITE_BAG" samples/box_orbit "$TMP/compressed/box_orbit.bag" --compressed --lz4 \
  --topics /stereo/left/image_raw/compressed /stereo/right/image_raw/compressed
"$WRITE_BAG" samples/box_orbit "$TMP/nocal/box_orbit.bag" --compressed --no-camera-info
"$WRITE_BAG" samples/box_approach "$TMP/approach/box_approach.bag" --compressed

"$BIN" --json calib "$TMP/raw/box_orbit.bag" >"$TMP/calib.json"
python3 - "$TMP/calib.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
assert c["layout"] == "ros1-bag" and c["calibration_format"] == "camera-info", c
PY

"$BIN" -q build samples/box_orbit "${ONE[@]}" -o "$TMP/folder.agm"
"$BIN" -q build "$TMP/raw/box_orbit.bag" "${ONE[@]}" -o "$TMP/raw.agm"
"$BIN" -q build "$TMP/compressed/box_orbit.bag" "${ONE[@]}" -o "$TMP/compressed.agm"
"$BIN" -q build "$TMP/nocal/box_orbit.bag" "${ONE[@]}" \
  --capture.calibration "$PWD/samples/box_orbit/calibration.yaml" -o "$TMP/file.agm"
for m in folder raw compressed file; do "$BIN" -q export "$TMP/$m.agm" --json "$TMP/$m.json"; done
python3 - "$TMP"/folder.json "$TMP"/raw.json "$TMP"/compressed.json "$TMP"/file.json <<'PY'
import json, sys
def flat(x):
    return [v for e in x for v in flat(e)] if isinstance(x, list) else [x]
def load(p):
    m = json.load(open(p))
    return flat(m["points_in_object"]), [flat(v["cam_from_object"]) for v in m["views"]]
ref_points, ref_views = load(sys.argv[1])
for path in sys.argv[2:]:
    points, views = load(path)
    assert len(points) == len(ref_points) > 0, (path, len(points), len(ref_points))
    assert len(views) == len(ref_views), (path, len(views), len(ref_views))
    dp = max(abs(a - b) for a, b in zip(points, ref_points))
    dv = max(abs(a - b) for v, w in zip(views, ref_views) for a, b in zip(v, w))
    assert dp <= 1e-9 and dv <= 1e-9, (path, dp, dv)
    print(f"{path}: {len(points) // 3} points, {len(views)} views, max point diff {dp:.3g} m, "
          f"max pose diff {dv:.3g}")
PY

# Detect: the same poses in the folder and in the bag; "ros" holds the same numbers.
"$BIN" -q grasp add "$TMP/folder.agm" -o "$TMP/grasped.agm" --name top --position 0,0,0 \
  --approach 0,0,-1 --closing 1,0,0 --approach-distance 0.12
"$BIN" -q detect "$TMP/grasped.agm" samples/box_approach -o "$TMP/folder.jsonl"
"$BIN" -q detect "$TMP/grasped.agm" "$TMP/approach/box_approach.bag" -o "$TMP/bag.jsonl"
python3 - "$TMP/folder.jsonl" "$TMP/bag.jsonl" <<'PY'
import json, math, sys
folder = [json.loads(l) for l in open(sys.argv[1])]
bag = [json.loads(l) for l in open(sys.argv[2])]
assert len(folder) == len(bag) > 0, (len(folder), len(bag))
start = 1700000000 * 10**9

def quaternion_matrix(q):
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]

def check_pose(stamped, T, stamp, frame_id):
    h = stamped["header"]
    assert h["stamp"]["sec"] * 10**9 + h["stamp"]["nanosec"] == stamp, (h, stamp)
    assert h["frame_id"] == frame_id, h
    p, q = stamped["pose"]["position"], stamped["pose"]["orientation"]
    assert max(abs(p["x"] - T[0][3]), abs(p["y"] - T[1][3]), abs(p["z"] - T[2][3])) < 1e-12
    n = math.sqrt(q["x"] ** 2 + q["y"] ** 2 + q["z"] ** 2 + q["w"] ** 2)
    assert abs(n - 1) < 1e-12 and q["w"] >= 0, q
    R = quaternion_matrix(q)
    return max(abs(R[i][j] - T[i][j]) for i in range(3) for j in range(3))

found = 0
worst_pose = worst_rot = 0.0
for i, (a, b) in enumerate(zip(folder, bag)):
    assert a["found"] == b["found"], (i, a["frame"], b["frame"])
    if not a["found"]:
        assert a["ros"] is None and b["ros"] is None
        continue
    found += 1
    worst_pose = max(worst_pose, max(abs(x - y) for r, s in zip(a["T_camera_object"],
                                     b["T_camera_object"]) for x, y in zip(r, s)))
    stamp = start + i * 10**8
    assert b["frame"] == f"{stamp}.png", b["frame"]
    worst_rot = max(worst_rot, check_pose(b["ros"]["pose"], b["T_camera_object"], stamp,
                                          "left_camera_optical_frame"))
    assert a["ros"]["pose"]["header"]["stamp"] == {"sec": 0, "nanosec": 0}
    assert len(b["ros"]["grasps"]) == len(b["grasps"]) == 1
    assert b["ros"]["grasps"][0]["pre_grasp_approach"]["desired_distance"] == 0.12
    for g, r in zip(b["grasps"], b["ros"]["grasps"]):
        assert r["id"] == g["name"]
        T = g["T_camera_grasp"]
        worst_rot = max(worst_rot, check_pose(r["grasp_pose"], T, stamp,
                                              "left_camera_optical_frame"))
        v = r["pre_grasp_approach"]["direction"]["vector"]
        assert max(abs(v["x"] - T[0][2]), abs(v["y"] - T[1][2]), abs(v["z"] - T[2][2])) < 1e-9
assert found > 0 and worst_pose <= 1e-9 and worst_rot < 1e-9, (found, worst_pose, worst_rot)
print(f"detect: {found} of {len(bag)} frames found in both, max pose diff {worst_pose:.3g}, "
      f"quaternion vs matrix max diff {worst_rot:.3g}")
PY

# Bad bags: exit 1, the topic or offset named, nothing written.
expect_rc 1 "$BIN" build "$TMP/nocal/box_orbit.bag" -o "$TMP/none.agm"
expect_err "/zed/zed_node/left/camera_info is absent"
[ ! -e "$TMP/none.agm" ] || fail "a model was written for a bag without calibration"
expect_rc 1 "$BIN" build "$TMP/raw/box_orbit.bag" --capture.left_topic /nope \
  --capture.right_topic /zed/zed_node/right/image_rect_color -o "$TMP/none.agm"
expect_err "topic /nope is not in the bag"
"$WRITE_BAG" samples/box_orbit "$TMP/wide.bag" --frames 2 --info-width 1280
expect_rc 1 "$BIN" detect "$TMP/grasped.agm" "$TMP/wide.bag" -o "$TMP/none.jsonl"
expect_err "describes 1280x540"
[ ! -e "$TMP/none.jsonl" ] || fail "detections were written for a bag of the wrong size"
cp "$TMP/approach/box_approach.bag" "$TMP/cut.bag"
size=$(stat -c %s "$TMP/cut.bag")
truncate -s $((size / 2)) "$TMP/cut.bag"
expect_rc 1 "$BIN" build "$TMP/cut.bag" -o "$TMP/none.agm"
expect_err "truncated at byte $((size / 2)): the index should start at byte"
[ ! -e "$TMP/none.agm" ] || fail "a model was written for a truncated bag"
echo "ros1_bag_cli_test: ok"
