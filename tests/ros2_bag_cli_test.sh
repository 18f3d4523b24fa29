#!/usr/bin/env bash
# End-to-end: samples/box_orbit written as a ROS 2 bag (CompressedImage with the JPEG bytes as they
# are, plus CameraInfo; Python's sqlite3) builds the same model as the folder capture, with the
# calibration file and with the bag's CameraInfo; samples/box_approach as a bag detects the same
# poses as the folder, stamped with the bag's stamps; a bag without calibration writes nothing.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"

# write_bag DIR CAMERA_INFO(0|1) [CAPTURE]: the bag of CAPTURE (default samples/box_orbit) in DIR.
write_bag() {
  python3 - "$1" "$2" "${3:-samples/box_orbit}" <<'PY'
import os, re, sqlite3, struct, sys
out, with_info, src = sys.argv[1], sys.argv[2] == "1", sys.argv[3]
os.makedirs(out)

def matrix(text, name):
    m = re.search(name + r":\s*!!opencv-matrix.*?data:\s*\[([^\]]*)\]", text, re.S)
    return [float(x) for x in m.group(1).replace("\n", " ").split(",")]

cal = open(os.path.join(src, "calibration.yaml")).read()
w = int(re.search(r"image_width:\s*(\d+)", cal).group(1))
h = int(re.search(r"image_height:\s*(\d+)", cal).group(1))
M1, D1, M2, D2 = (matrix(cal, n) for n in ("M1", "D1", "M2", "D2"))
R, T = matrix(cal, "R"), matrix(cal, "T")

class Cdr:
    def __init__(self): self.b = bytearray(b"\x00\x01\x00\x00")
    def put(self, fmt, v):
        n = struct.calcsize(fmt)
        while (len(self.b) - 4) % n: self.b.append(0)
        self.b += struct.pack("<" + fmt, v)
    def string(self, s):
        self.put("I", len(s) + 1); self.b += s.encode() + b"\x00"
    def header(self, stamp):
        self.put("i", stamp // 10**9); self.put("I", stamp % 10**9); self.string("camera")

def camera_info(stamp, K, D, Rr, P):
    c = Cdr(); c.header(stamp); c.put("I", h); c.put("I", w); c.string("plumb_bob")
    c.put("I", len(D))
    for x in D + K + Rr + P: c.put("d", x)
    for _ in range(6): c.put("I", 0)
    c.b.append(0)
    return bytes(c.b)

db = sqlite3.connect(os.path.join(out, "bag_0.db3"))
db.executescript(
    "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,"
    " serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
    "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,"
    " timestamp INTEGER NOT NULL, data BLOB NOT NULL);")
img = "sensor_msgs/msg/CompressedImage"
topics = [(1, "/stereo/left/image_raw/compressed", img), (2, "/stereo/right/image_raw/compressed", img)]
if with_info:
    topics += [(3, "/stereo/left/camera_info", "sensor_msgs/msg/CameraInfo"),
               (4, "/stereo/right/camera_info", "sensor_msgs/msg/CameraInfo")]
db.executemany("INSERT INTO topics VALUES (?, ?, ?, 'cdr', '')", topics)
start = 1700000000 * 10**9
if with_info:
    # Left: R = I, P = [K | 0]. Right: R_right = R^T, so right_from_left = R_right^T R_left = R,
    # and P = K2 [I | R_right T] (its rectified frame is the left one moved by R_right T).
    Rt = [R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8]]
    t = [sum(Rt[3 * i + j] * T[j] for j in range(3)) for i in range(3)]
    fx, cx, fy, cy = M2[0], M2[2], M2[4], M2[5]
    P2 = [fx, 0, cx, fx * t[0] + cx * t[2], 0, fy, cy, fy * t[1] + cy * t[2], 0, 0, 1, t[2]]
    P1 = [M1[0], 0, M1[2], 0, 0, M1[4], M1[5], 0, 0, 0, 1, 0]
    db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (3, ?, ?)",
               (start, camera_info(start, M1, D1, [1, 0, 0, 0, 1, 0, 0, 0, 1], P1)))
    db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (4, ?, ?)",
               (start, camera_info(start, M2, D2, Rt, P2)))
for i, name in enumerate(sorted(os.listdir(os.path.join(src, "left")))):
    for topic, side in ((1, "left"), (2, "right")):
        stamp = start + i * 10**8 + (topic - 1) * 10**6
        c = Cdr(); c.header(stamp); c.string("jpeg")
        data = open(os.path.join(src, side, name), "rb").read()
        c.put("I", len(data)); c.b += data
        db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                   (topic, stamp, bytes(c.b)))
db.commit()
open(os.path.join(out, "metadata.yaml"), "w").write(
    "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
    "  relative_file_paths:\n    - bag_0.db3\n")
PY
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
