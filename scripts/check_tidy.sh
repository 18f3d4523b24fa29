#!/usr/bin/env bash
# Runs clang-tidy (Debian's clang-tidy package) with the repository's .clang-tidy on the project's
# .cc files, two at a time. It needs a configured and built build folder: the flags come from
# build/compile_commands.json (CMAKE_EXPORT_COMPILE_COMMANDS) and the studio's files include
# headers that the build generates (Qt's moc/uic). CI (.ci/run) runs it after scripts/test.sh.
#
#   scripts/check_tidy.sh [DIR...]     folders to check (default: io modeling; app and viewer can
#                                      be given, CI leaves them out for time, see README)
#   AEROGRASP_TIDY_TESTS=1             the tests' .cc files (*_test.cc) too (default: left out)
#   AEROGRASP_TIDY_JOBS=N              parallel clang-tidy processes (default 2)
#   AEROGRASP_TIDY_BUILD=DIR           build folder (default build)
# Prints each file's findings and exits 1 when there are any; .clang-tidy turns every enabled
# check into an error.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-tidy >/dev/null || { echo "check_tidy: clang-tidy is not installed" >&2; exit 2; }
build=${AEROGRASP_TIDY_BUILD:-build}
jobs=${AEROGRASP_TIDY_JOBS:-2}
db="$build/compile_commands.json"
[ -f "$db" ] || { echo "check_tidy: $db not found (configure and build first: scripts/build.sh)" >&2; exit 2; }
dirs=("$@")
[ ${#dirs[@]} -gt 0 ] || dirs=(io modeling)

# The .cc files of those folders that the build compiles (so that their flags are known).
mapfile -t files < <(python3 - "$db" "$PWD" "${AEROGRASP_TIDY_TESTS:-0}" "${dirs[@]}" <<'EOF'
import json, os, sys
db, root, tests, dirs = sys.argv[1], sys.argv[2], sys.argv[3] == "1", sys.argv[4:]
seen = set()
for entry in json.load(open(db)):
    path = os.path.relpath(os.path.join(entry["directory"], entry["file"]), root)
    if not tests and path.endswith("_test.cc"):
        continue
    if path.endswith(".cc") and any(path.startswith(d.rstrip("/") + "/") for d in dirs):
        seen.add(path)
print("\n".join(sorted(seen)))
EOF
)
[ ${#files[@]} -gt 0 ] || { echo "check_tidy: no .cc files of ${dirs[*]} in $db" >&2; exit 2; }

logs=$(mktemp -d "${TMPDIR:-/tmp}/check_tidy.XXXXXX")
trap 'rm -rf "$logs"' EXIT
start=$(date +%s)
export build logs
printf '%s\n' "${files[@]}" | xargs -P "$jobs" -I{} bash -c \
  'f={}; clang-tidy -p "$build" --quiet "$f" >"$logs/$(echo "$f" | tr / _).log" 2>&1 ||
   echo "$f" >>"$logs/failed"'
if [ -f "$logs/failed" ]; then
  mapfile -t failed < <(sort "$logs/failed")
  for f in "${failed[@]}"; do
    grep -v ' warnings\? generated\.$\|^Suppressed \|^Use -header-filter\|^Use -system-headers' \
      "$logs/$(echo "$f" | tr / _).log" || true
  done
  echo "check_tidy: ${#failed[@]} of ${#files[@]} file(s) have findings (.clang-tidy):" >&2
  printf '  %s\n' "${failed[@]}" >&2
  exit 1
fi
echo "check_tidy: ${#files[@]} files clean ($(( $(date +%s) - start )) s, $jobs jobs)"
