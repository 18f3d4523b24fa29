#!/usr/bin/env bash
# End-to-end: `aerograsp synth` writes a readable capture, reports JSON, refuses to overwrite,
# honours --config/--write-config, and returns 2 on usage errors.
set -euo pipefail
source "$(dirname "$0")/cli_test_lib.sh"

"$BIN" --json synth "$TMP/cap" --kind random --frames 3 --size 192x108 --seed 4 >"$TMP/out.json"
grep -q '"frames": 3' "$TMP/out.json" || fail "JSON summary lacks frames: $(cat "$TMP/out.json")"
grep -q '"kind": "random"' "$TMP/out.json" || fail "JSON summary lacks kind"
for f in calibration.yaml gt.json left/000000.png right/000002.png; do
  [ -s "$TMP/cap/$f" ] || fail "missing $f"
done
ls "$TMP" | grep -q tmp- && fail "temporary folder left behind"

set +e
"$BIN" -q synth "$TMP/cap" --frames 2 --size 192x108 2>"$TMP/err"
rc=$?
set -e
[ $rc -eq 1 ] || fail "overwrite without --force returned $rc, expected 1"
grep -q "not empty" "$TMP/err" || fail "overwrite refusal message: $(cat "$TMP/err")"

"$BIN" -q synth "$TMP/cap" --force --frames 2 --size 192x108 --write-config "$TMP/config.json"
grep -q '"orbit_radius_m"' "$TMP/config.json" || fail "--write-config lacks synth options"
sed 's/"orbit_radius_m": [0-9.]*/"orbit_radius_m": 0.7/' "$TMP/config.json" >"$TMP/config2.json"
"$BIN" -q synth "$TMP/cap2" --frames 2 --size 192x108 --config "$TMP/config2.json"
grep -q '"orbit_radius_m":0.7' "$TMP/cap2/gt.json" || fail "--config value not used"

set +e
"$BIN" -q synth "$TMP/cap3" --size 192by108 2>/dev/null
rc=$?
set -e
[ $rc -eq 2 ] || fail "bad --size returned $rc, expected 2"
[ -e "$TMP/cap3" ] && fail "a usage error wrote output"
echo "synth_cli_test: ok"
