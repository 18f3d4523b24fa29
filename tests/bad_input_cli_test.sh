#!/usr/bin/env bash
# End-to-end: damaged captures, a full disk, killed writers and ambiguous inputs. Each case checks
# the exit code, that the message names the file or frame, that inputs are unchanged and that no
# partial output or temporary file is left (the README's "What happens on bad input").
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"
no_temp_files() {  # no_temp_files DIR: nothing named *.tmp.<pid> is left in DIR
  local left
  left=$(find "$1" -name '*.tmp.*' | head -3)
  [ -z "$left" ] || fail "temporary files left behind: $left"
}

M="$TMP/box.agm"
expect_rc 0 "$BIN" build samples/box_orbit -o "$M"

# A capture with a JPEG cut in half in the middle (a copy interrupted, a card pulled out).
CAP="$TMP/approach"
cp -r samples/box_approach "$CAP"
FRAMES=$(ls "$CAP/left" | wc -l)
head -c 4000 samples/box_approach/left/000010.jpg >"$CAP/left/000010.jpg"
cp "$CAP/left/000010.jpg" "$TMP/damaged.before"

# detect: one result line per frame and model, the damaged frame as a line with its error, the
# frames after it still processed, exit 1 and a warning naming the file.
expect_rc 1 "$BIN" detect "$M" "$CAP"
python3 - "$TMP/out" "$FRAMES" <<'EOF' || fail "the result lines are wrong: $(grep 000010 "$TMP/out")"
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
assert len(lines) == int(sys.argv[2]), len(lines)
bad = [l for l in lines if "error" in l]
assert [l["frame"] for l in bad] == ["000010.jpg"], bad
assert "left/000010.jpg: damaged image (truncated JPEG" in bad[0]["error"], bad[0]
after = lines[11:]
assert sum(l["found"] for l in after) >= len(after) - 3, "the frames after the damaged one were not processed"
EOF
expect_err "left/000010.jpg: damaged image (truncated JPEG: the file ends before its end-of-image marker)"
expect_err "1 of $FRAMES frames could not be read or processed"
cmp -s "$CAP/left/000010.jpg" "$TMP/damaged.before" || fail "the damaged input was changed"

# The same into a file: all lines are there, the temporary file is gone.
expect_rc 1 "$BIN" -q detect "$M" "$CAP" -o "$TMP/log.jsonl"
[ "$(wc -l <"$TMP/log.jsonl")" -eq "$FRAMES" ] || fail "the log file lacks lines"
no_temp_files "$TMP"

# --stop-on-bad-frame: the lines up to and including the damaged frame, then exit 1.
expect_rc 1 "$BIN" -q detect "$M" "$CAP" -o "$TMP/stop.jsonl" --stop-on-bad-frame
[ "$(wc -l <"$TMP/stop.jsonl")" -eq 11 ] || fail "expected 11 lines up to the bad frame, got $(wc -l <"$TMP/stop.jsonl")"
tail -1 "$TMP/stop.jsonl" | grep -qF '"error"' || fail "the last line is not the bad frame's"
expect_err "frame 000010.jpg: $CAP/left/000010.jpg: damaged image"
no_temp_files "$TMP"

# build: a damaged first frame is named, no model is written.
CAP2="$TMP/orbit"
cp -r samples/box_orbit "$CAP2"
head -c 3000 samples/box_orbit/right/000000.jpg >"$CAP2/right/000000.jpg"
expect_rc 1 "$BIN" build "$CAP2" -o "$TMP/orbit.agm"
expect_err "$CAP2/right/000000.jpg: damaged image (truncated JPEG"
[ ! -e "$TMP/orbit.agm" ] || fail "a model was written from a damaged capture"
no_temp_files "$TMP"

# A truncated PNG mask is named too.
mkdir -p "$CAP2/masks/left"
cp -r samples/box_orbit/right/000000.jpg "$CAP2/right/000000.jpg"
python3 - "$CAP2/masks/left/000003.jpg.png" <<'EOF'
import struct, sys, zlib
w, h = 960, 540
raw = b"".join(b"\0" + b"\xff" * w for _ in range(h))
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xffffffff)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0)) + \
      chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png[: len(png) // 2])
EOF
expect_rc 1 "$BIN" build "$CAP2" -o "$TMP/orbit.agm" --keyframes.mode all
expect_err "masks/left/000003.jpg.png: damaged mask (truncated PNG"
rm -rf "$CAP2/masks"

# The same model twice cannot be told apart in the lines: refused. Two files of one name can.
expect_rc 2 "$BIN" detect "$M" "$TMP/../$(basename "$TMP")/box.agm" samples/box_approach
expect_err "is given twice"
cp "$M" "$TMP/box-copy.agm"
CAP3="$TMP/three"
mkdir -p "$CAP3/left" "$CAP3/right"
cp samples/box_approach/calibration.yaml "$CAP3/"
cp samples/box_approach/left/00000[0-2].jpg "$CAP3/left/"
cp samples/box_approach/right/00000[0-2].jpg "$CAP3/right/"
expect_rc 0 "$BIN" -q detect "$M" "$TMP/box-copy.agm" "$CAP3"
[ "$(grep -c "\"model_file\":\"$M\"" "$TMP/out")" -eq 3 ] || fail "lines do not name the first model file"
[ "$(grep -c "\"model_file\":\"$TMP/box-copy.agm\"" "$TMP/out")" -eq 3 ] || fail "lines do not name the second model file"

# Ground truth with a pose that is no rotation is refused, naming the frame.
python3 - samples/box_approach/gt.json "$CAP3/gt.json" <<'EOF'
import json, sys
gt = json.load(open(sys.argv[1]))
T = gt["frames"][1]["T_left_from_object"]
for r in range(3):
    T[r][0] *= 1.01
json.dump(gt, open(sys.argv[2], "w"))
EOF
expect_rc 1 "$BIN" -q detect "$M" "$CAP3" --ground-truth "$CAP3/gt.json"
expect_err "$CAP3/gt.json: frame 000001.jpg: T_left_from_object is not a rigid transform"

# A full disk during a multi-file export: all or nothing. `ulimit -f` makes every write past
# 64 KiB fail as a full disk does (EFBIG); the JSON export is larger than that, the PLY is not.
OUT="$TMP/export"
mkdir -p "$OUT"
echo old-ply >"$OUT/box.ply"
echo old-json >"$OUT/box.json"
set +e
(trap '' XFSZ; ulimit -f 64; "$BIN" export "$M" --ply "$OUT/box.ply" --json "$OUT/box.json" \
  >"$TMP/out" 2>"$TMP/err")
rc=$?
set -e
[ $rc -eq 1 ] || fail "export on a full disk returned $rc: $(cat "$TMP/err")"
expect_err "$OUT/box.json: write failed (disk full?)"
[ "$(cat "$OUT/box.ply")" = old-ply ] || fail "the PLY was replaced although the JSON failed"
[ "$(cat "$OUT/box.json")" = old-json ] || fail "the JSON was changed"
no_temp_files "$OUT"
# The COLMAP model's three files: the same.
mkdir -p "$OUT/colmap"
for f in cameras images points3D; do echo "old $f" >"$OUT/colmap/$f.txt"; done
set +e
(trap '' XFSZ; ulimit -f 64; "$BIN" export "$M" --colmap "$OUT/colmap" >"$TMP/out" 2>"$TMP/err")
rc=$?
set -e
[ $rc -eq 1 ] || fail "export --colmap on a full disk returned $rc: $(cat "$TMP/err")"
for f in cameras images points3D; do
  [ "$(cat "$OUT/colmap/$f.txt")" = "old $f" ] || fail "colmap/$f.txt was replaced although another file failed"
done
no_temp_files "$OUT"
expect_rc 0 "$BIN" export "$M" --ply "$OUT/box.ply" --json "$OUT/box.json" --colmap "$OUT/colmap"
head -c 3 "$OUT/box.ply" | grep -q ply || fail "the PLY was not written"
grep -q "^# Camera list" "$OUT/colmap/cameras.txt" || fail "cameras.txt was not written"

# Temporary files of a writer that was killed (kill -9) are removed by the next write of the
# same output; those of a running process are left alone.
sleep 0 &
DEAD=$!
wait $DEAD
echo partial >"$OUT/box.ply.tmp.$DEAD"
echo partial >"$OUT/box.ply.tmp.$$"
expect_rc 0 "$BIN" export "$M" --ply "$OUT/box.ply"
[ ! -e "$OUT/box.ply.tmp.$DEAD" ] || fail "the dead writer's temporary file was left"
[ -e "$OUT/box.ply.tmp.$$" ] || fail "a running process's temporary file was removed"
rm "$OUT/box.ply.tmp.$$"
cp "$M" "$TMP/edit.agm"
echo partial >"$TMP/edit.agm.tmp.$DEAD"
expect_rc 0 "$BIN" grasp add "$TMP/edit.agm" --name top --position 0,0,0.07 --approach 0,0,-1 \
  --closing 1,0,0 --width 0.05
[ ! -e "$TMP/edit.agm.tmp.$DEAD" ] || fail "grasp add left the dead writer's temporary file"
echo "bad_input_cli_test: ok"
