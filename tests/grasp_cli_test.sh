#!/usr/bin/env bash
# End-to-end: `aerograsp grasp add|list|remove|suggest` on a model built from the bundled sample.
# Good edits round-trip through the file (JSON listing); bad input (a missing file, bad numbers,
# an unknown grasp name, a taken name, non-orthogonal axes, bad options) gives a message naming
# the thing, a non-zero exit, and leaves the model file byte for byte as it was.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"
M="$TMP/box.agm"
"$BIN" -q build samples/box_orbit -o "$M"

# add, list (JSON), the file keeps the grasp.
"$BIN" -q grasp add "$M" --name top --position 0,0,0.07 --approach 0,0,-1 --closing 0,1,0 \
  --width 0.11
"$BIN" -q grasp add "$M" --name side --position 0.08,0,0.035 --approach -1,0,0 --closing 0,1,0
"$BIN" --json grasp list "$M" >"$TMP/list.json"
python3 - "$TMP/list.json" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))["grasps"]
assert [x["name"] for x in g] == ["top", "side"], g
top = g[0]
assert top["position_m"] == [0.0, 0.0, 0.07], top
assert top["approach"] == [0.0, 0.0, -1.0] and top["closing"] == [0.0, 1.0, 0.0], top
assert abs(top["opening_width_m"] - 0.11) < 1e-12, top
assert abs(g[1]["opening_width_m"] - 0.08) < 1e-12, g[1]  # The default width.
PY

# Bad input: a clear message, a non-zero exit, the model unchanged, no temporary file left.
cp "$M" "$TMP/before.agm"
unchanged() {
  cmp -s "$M" "$TMP/before.agm" || fail "the model changed after a failed command"
  ! ls "$TMP" | grep -q '\.tmp' || fail "temporary file left behind"
}
expect_rc 1 "$BIN" grasp list "$TMP/no_such.agm"; expect_err "no_such.agm"
expect_rc 1 "$BIN" grasp add "$TMP/no_such.agm" --name a --position 0,0,0 --approach 0,0,-1 \
  --closing 1,0,0; expect_err "no_such.agm"
[ ! -e "$TMP/no_such.agm" ] || fail "a model was written for a missing file"
expect_rc 2 "$BIN" grasp add "$M" --name a --position 0,abc,0 --approach 0,0,-1 --closing 1,0,0
expect_err "--position"; expect_err "abc"; unchanged
expect_rc 2 "$BIN" grasp add "$M" --name a --position 0,0 --approach 0,0,-1 --closing 1,0,0
expect_err "expected 3 comma-separated values"; unchanged
expect_rc 1 "$BIN" grasp add "$M" --name a --position 0,0,0 --approach 0,0,-1 --closing 1,0,1
expect_err "grasp 'a'"; expect_err "orthogonal"; unchanged
expect_rc 2 "$BIN" grasp add "$M" --name a --position 0,0,0 --approach 0,0,-1 --closing 1,0,0 \
  --width -0.01; expect_err "--width: the opening must be more than 0 m"; unchanged
# One unit convention: lengths are metres unless they carry a unit; values the object or the
# gripper cannot have are refused (a grasp 75 m away, a 120 m gripper, an opening over the
# gripper's), each naming the option and the unit.
expect_rc 2 "$BIN" grasp add "$M" --name far --position 0,0,75 --approach 0,0,-1 --closing 1,0,0
expect_err "--position: (0.0, 0.0, 75000.0) mm lies"; expect_err "outside the bounding box of $M"
expect_err "lengths are in metres unless a unit is given, e.g. 0,0,75mm"; unchanged
expect_rc 2 "$BIN" grasp add "$M" --name wide --position 0,0,70mm --approach 0,0,-1 \
  --closing 1,0,0 --width 200mm
expect_err "--width: an opening of 200.0 mm is wider than the gripper's 120.0 mm"; unchanged
expect_rc 2 "$BIN" grasp add "$M" --name bad --position 0,0,7furlongs --approach 0,0,-1 \
  --closing 1,0,0; expect_err "--position: cannot read '7furlongs'"; unchanged
expect_rc 2 "$BIN" grasp suggest "$M" --gripper-width 120
expect_err "option gripper.max_opening_m: value 120 m is outside [0.005, 1] m (lengths are in metres unless a unit is given, e.g. 120mm)"
expect_rc 2 "$BIN" grasp suggest "$M" --gripper.max_opening_m 120
expect_err "value 120 m is outside"
cp "$M" "$TMP/units.agm"
expect_rc 0 "$BIN" grasp add "$TMP/units.agm" --name mm --position 0,0,70mm --approach 0,0,-1 \
  --closing 1,0,0 --width 11cm --approach-distance 100mm --gripper.max_opening_m 150mm
"$BIN" --json grasp list "$TMP/units.agm" >"$TMP/units.json"
python3 - "$TMP/units.json" <<'PY'
import json, sys
g = [x for x in json.load(open(sys.argv[1]))["grasps"] if x["name"] == "mm"][0]
assert max(abs(a - b) for a, b in zip(g["position_m"], [0, 0, 0.07])) < 1e-12, g
assert abs(g["opening_width_m"] - 0.11) < 1e-12 and abs(g["approach_distance_m"] - 0.1) < 1e-12, g
PY
expect_rc 0 "$BIN" grasp suggest "$M" --gripper-width 120mm --top 2
grep -qF "gripper 120.0 mm" "$TMP/out" || fail "the suggestion does not use the 120 mm gripper: $(cat "$TMP/out")"
expect_rc 1 "$BIN" grasp add "$M" --name top --position 0,0,0 --approach 0,0,-1 --closing 1,0,0
expect_err "'top'"; unchanged
# Names the model cannot hold (invalid UTF-8, terminal control characters) are refused before
# anything is read or written, and the message shows them escaped, never raw.
expect_rc 2 "$BIN" grasp add "$M" --name $'\xff\xfe' --position 0,0,0 --approach 0,0,-1 \
  --closing 1,0,0; expect_err "--name"; expect_err "not valid UTF-8 (byte 0xff at offset 0)"
unchanged
expect_rc 2 "$BIN" grasp add "$M" --name $'\e[31mred\a' --position 0,0,0 --approach 0,0,-1 \
  --closing 1,0,0; expect_err "control character U+001B"; expect_err '\x1b[31mred\x07'
! grep -q $'\e' "$TMP/err" || fail "a raw escape character reached the terminal"
unchanged
expect_rc 2 "$BIN" grasp add "$M" --name $'a\r\nb' --position 0,0,0 --approach 0,0,-1 \
  --closing 1,0,0; expect_err "control character U+000D"; unchanged
expect_rc 2 "$BIN" grasp remove "$M" --name $'\e]0;title\a'; expect_err "U+001B"; unchanged
expect_rc 1 "$BIN" grasp remove "$M" --name nosuch; expect_err "'nosuch'"; expect_err "top, side"
unchanged
# One unknown name among good ones removes nothing.
expect_rc 1 "$BIN" grasp remove "$M" --name top --name nosuch; expect_err "'nosuch'"; unchanged
expect_rc 2 "$BIN" grasp suggest "$M" --friction -1; expect_err "grasp.friction"; unchanged
expect_rc 2 "$BIN" grasp suggest "$M" --camera-from-object 1,2,x; expect_err "--camera-from-object"
unchanged
expect_rc 2 "$BIN" grasp suggest "$M" -o "$TMP/other.agm"; expect_err "--write"; unchanged
[ ! -e "$TMP/other.agm" ] || fail "--output without --write wrote a file"

# remove.
"$BIN" -q grasp remove "$M" --name side
"$BIN" --json grasp list "$M" >"$TMP/list.json"
python3 -c 'import json,sys; g=json.load(open(sys.argv[1]))["grasps"]; assert [x["name"] for x in g] == ["top"], g' \
  "$TMP/list.json"

# suggest on the built model: across the box's 0.10 m sides; --write -o leaves MODEL as it is.
cp "$M" "$TMP/before.agm"
"$BIN" --json grasp suggest "$M" --top 3 --write -o "$TMP/suggested.agm" >"$TMP/suggest.json"
unchanged
python3 - "$TMP/suggest.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["points"] > 300, s["points"]
top = s["suggestions"][0]
(ax, ay, az), (bx, by, bz) = top["contacts_m"]
assert ay * by < 0 and abs(abs(ay) - 0.05) < 0.004 and abs(abs(by) - 0.05) < 0.004, top
assert abs(top["width_m"] - 0.10) < 0.002, top["width_m"]
assert abs(top["closing"][1]) > 0.98, top["closing"]
assert len(s["suggestions"]) == 3, len(s["suggestions"])
print("grasp_cli_test: top suggestion width %.1f mm, contacts y %.1f / %.1f mm"
      % (1000 * top["width_m"], 1000 * ay, 1000 * by))
PY
"$BIN" --json grasp list "$TMP/suggested.agm" >"$TMP/list.json"
python3 -c 'import json,sys; g=json.load(open(sys.argv[1]))["grasps"]; assert [x["name"] for x in g] == ["top", "suggested-1", "suggested-2", "suggested-3"], g' \
  "$TMP/list.json"
echo "grasp_cli_test: ok"
