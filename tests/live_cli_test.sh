#!/usr/bin/env bash
# End-to-end: `detect --live`. A recording played back without a clock gives the lines `detect`
# gives on the capture (the same detections frame for frame); played back at 60 fps every frame is
# either a result line or counted as dropped; Ctrl-C ends a live run normally with its summary;
# cameras and pipelines that are not there fail with a message naming them.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"

M="$TMP/box.agm"
CAP=samples/box_approach
FRAMES=$(ls "$CAP/left" | wc -l)
expect_rc 0 "$BIN" -q build samples/box_orbit -o "$M"

expect_rc 0 "$BIN" -q detect "$M" "$CAP" -o "$TMP/capture.jsonl"
expect_rc 0 "$BIN" --json detect "$M" --live "$CAP" --live-rate 0 -o "$TMP/live0.jsonl"
python3 - "$TMP/capture.jsonl" "$TMP/live0.jsonl" "$TMP/out" <<'EOF' || fail "--live-rate 0 differs from detect"
import json, sys
def unstamped(x):
    # The "ros" headers: the capture has no stamps (0), the live source stamps its own clock.
    if isinstance(x, dict):
        return {k: unstamped(v) for k, v in x.items() if k != "stamp"}
    if isinstance(x, list):
        return [unstamped(v) for v in x]
    return x
def lines(path):
    out = []
    for l in open(path):
        d = json.loads(l)
        for k in ("time_ms", "latency_ms", "timestamp_s", "dropped_before"):
            d.pop(k, None)
        out.append(unstamped(d))
    return out
for l in open(sys.argv[2]):
    d = json.loads(l)
    if d.get("ros"):
        st = d["ros"]["pose"]["header"]["stamp"]
        assert abs(st["sec"] + 1e-9 * st["nanosec"] - d["timestamp_s"]) < 1e-6, (st, d["timestamp_s"])
a, b = lines(sys.argv[1]), lines(sys.argv[2])
assert len(a) == len(b), (len(a), len(b))
for x, y in zip(a, b):
    assert x == y, (x["frame"], x, y)
assert sum(d["found"] for d in a) >= len(a) // 2, "the object is rarely found"
live = [json.loads(l) for l in open(sys.argv[2])]
assert all(l["latency_ms"] >= 0 and l["dropped_before"] == 0 for l in live)
s = json.load(open(sys.argv[3]))
assert s["dropped"] == 0 and s["frames_processed"] == len(a), s
EOF

# --live-filter: a filtered pose beside the raw one on every line where the object was found.
expect_rc 0 "$BIN" -q detect "$M" --live "$CAP" --live-rate 0 --live-filter -o "$TMP/filter.jsonl"
python3 - "$TMP/filter.jsonl" <<'EOF' || fail "--live-filter lines are wrong"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
assert lines and all("filtered" in l for l in lines)
for l in lines:
    assert (l["filtered"] is not None) == l["found"], l["frame"]
    if l["found"]:
        f = l["filtered"]
        assert len(f["T_camera_object"]) == 4 and len(f["grasps"]) == len(l["grasps"]), l["frame"]
        assert abs(f["T_camera_object"][2][3] - l["T_camera_object"][2][3]) < 0.05, l["frame"]
EOF

# Real time at 60 fps: frames that come while the detector is busy are dropped, and counted.
expect_rc 0 "$BIN" --json detect "$M" --live "$CAP" --live-rate 60 -o "$TMP/live60.jsonl"
python3 - "$TMP/live60.jsonl" "$TMP/out" "$FRAMES" <<'EOF' || fail "--live-rate 60 lost frames: $(cat "$TMP/out")"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
s = json.load(open(sys.argv[2]))
frames = int(sys.argv[3])
assert s["frames"] == frames, s
assert s["frames_processed"] == len(lines), (s, len(lines))
assert s["frames_processed"] + s["dropped"] == frames, s
assert s["dropped_by_source"] + s["dropped_waiting"] == s["dropped"], s
# Each line says how many frames were dropped before it; with the trailing ones, all of them.
assert sum(l["dropped_before"] for l in lines) <= s["dropped"], s
names = [l["frame"] for l in lines]
assert names == sorted(names), names
EOF

# Ctrl-C: the normal end of a live run (exit 0, the lines so far kept, the summary printed).
set +e
"$BIN" detect "$M" --live "$CAP" --live-rate 4 -o "$TMP/int.jsonl" >"$TMP/out" 2>"$TMP/err" &
pid=$!
for _ in $(seq 100); do
  grep -q "live:" "$TMP/out" 2>/dev/null && break
  sleep 0.1
done
sleep 1
kill -INT $pid
wait $pid
rc=$?
set -e
[ $rc -eq 0 ] || fail "Ctrl-C returned $rc: $(cat "$TMP/err")"
grep -q "stopped (Ctrl-C)" "$TMP/out" || fail "no summary after Ctrl-C: $(cat "$TMP/out")"
[ -f "$TMP/int.jsonl" ] || fail "the lines were not kept after Ctrl-C"

# No camera here: a device that is absent, a pipeline that does not open, a missing calibration.
expect_rc 1 "$BIN" detect "$M" --live /dev/video97 --live-calibration "$CAP/calibration.yaml"
expect_err "/dev/video97"
expect_rc 1 "$BIN" detect "$M" --live v4l2:/dev/video97
expect_err "--live-calibration"
expect_rc 1 "$BIN" detect "$M" --live "gst:nosuchelement ! appsink" \
  --live-calibration "$CAP/calibration.yaml"
expect_err "GStreamer pipeline 'nosuchelement ! appsink'"
expect_rc 1 "$BIN" detect "$M" --live "$TMP/nothing-here"
expect_err "$TMP/nothing-here"
# Usage errors: 2.
expect_rc 2 "$BIN" detect "$M" --live "$CAP" --live-rate -1
expect_err "--live-rate"
expect_rc 2 "$BIN" detect "$M" --live "$CAP" --live-size 1280by720
expect_err "--live-size"
expect_rc 2 "$BIN" detect "$M"
expect_err "--live"
echo "live_cli_test: ok"
