#!/usr/bin/env python3
"""Writes a capture folder as a ROS 2 bag, the way rosbag2's SQLite3 storage does.

Every left/right image pair becomes two sensor_msgs/msg/CompressedImage messages (the image
file's bytes as they are, 'jpeg' or 'png') on /stereo/{left,right}/image_raw/compressed, stamped
1700000000 s + i * 100 ms (the right image 1 ms later), plus one sensor_msgs/msg/CameraInfo per
camera at the start, from the capture's OpenCV stereo calibration.yaml (left R = I,
P = [K | 0]; right R = R^T, P = K2 [I | R^T T]). Used by the ROS 2 bag tests and to make the
fuzz_ros2_bag seeds; needs only Python's standard library.
"""
import argparse, os, re, sqlite3, struct

args = argparse.ArgumentParser(description=__doc__)
args.add_argument("capture", help="capture folder: left/, right/, calibration.yaml (OpenCV stereo)")
args.add_argument("out", help="bag folder to create (bag_0.db3 and metadata.yaml)")
args.add_argument("--no-camera-info", action="store_true", help="leave out the CameraInfo topics")
args.add_argument("--frames", type=int, default=0, help="first N frames only (0: all)")
args.add_argument("--page-size", type=int, default=0, help="SQLite page size (0: SQLite's default)")
a = args.parse_args()
src, out, with_info = a.capture, a.out, not a.no_camera_info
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
if a.page_size:
    db.execute(f"PRAGMA page_size = {a.page_size}")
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
names = sorted(os.listdir(os.path.join(src, "left")))
for i, name in enumerate(names[:a.frames] if a.frames > 0 else names):
    for topic, side in ((1, "left"), (2, "right")):
        stamp = start + i * 10**8 + (topic - 1) * 10**6
        c = Cdr(); c.header(stamp)
        c.string("png" if name.lower().endswith(".png") else "jpeg")
        data = open(os.path.join(src, side, name), "rb").read()
        c.put("I", len(data)); c.b += data
        db.execute("INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)",
                   (topic, stamp, bytes(c.b)))
db.commit()
open(os.path.join(out, "metadata.yaml"), "w").write(
    "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n"
    "  relative_file_paths:\n    - bag_0.db3\n")
