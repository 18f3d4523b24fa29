# Shared by the command-line tests (sourced after `set -euo pipefail`): the program under test,
# a scratch folder removed on exit, and the checks.
BIN=${1:-${AEROGRASP_BIN:-build/bin/aerograsp}}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
expect_rc() {  # expect_rc CODE command...: runs it, output in $TMP/out and $TMP/err
  local want=$1; shift
  set +e; "$@" >"$TMP/out" 2>"$TMP/err"; local rc=$?; set -e
  [ $rc -eq "$want" ] || fail "$* returned $rc, expected $want: $(cat "$TMP/err")"
}
expect_err() {  # expect_err TEXT: the last command's stderr names TEXT
  grep -qF -- "$1" "$TMP/err" || fail "the error does not name '$1': $(cat "$TMP/err")"
}
