#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz into build-fuzz/ (clang, ASan + UBSan) and runs each
# for SECONDS (default 60) on a copy of its seed corpus.
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default: every target)
#
# New corpus entries go to build-fuzz/corpus/<target> (kept between runs), crashes, timeouts and
# out-of-memory inputs to build-fuzz/artifacts/<target>/, logs to build-fuzz/logs/<target>.log.
# Prints one line per target and exits 1 when any target found something. Reproduce a finding
# with `build-fuzz/fuzz/<target> <artifact>`.
#
# AEROGRASP_FUZZ_SEED=N fixes libFuzzer's seed (CI uses 1, so a red run can be replayed with the
# same mutations); unset, every run draws a new seed and explores further.
set -euo pipefail
cd "$(dirname "$0")/.."

SECONDS_PER_TARGET=60
if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then
  SECONDS_PER_TARGET=$1
  shift
fi
ALL=(fuzz_model_reader fuzz_calibration fuzz_capture fuzz_options fuzz_ground_truth fuzz_ros2_bag)
# ROS 1 bags: only where the rosbag storage library is installed (scripts/setup.sh).
[ -f /usr/include/rosbag/bag.h ] && ALL+=(fuzz_ros1_bag)
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=("${ALL[@]}")
for t in "${TARGETS[@]}"; do
  if [ ! -f "tests/fuzz/$t.cc" ]; then
    echo "fuzz: unknown target '$t' (targets: ${ALL[*]})" >&2
    exit 2
  fi
done

B=build-fuzz
if [ ! -f "$B/build.ninja" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DAEROGRASP_BUILD_FUZZERS=ON -DAEROGRASP_BUILD_GUI=OFF -DAEROGRASP_BUILD_TESTS=OFF >/dev/null
fi
ninja -C "$B" -j "${AEROGRASP_JOBS:-2}" "${TARGETS[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
found=0
printf '%-20s %8s %12s %9s %7s %7s  %s\n' target seconds executions exec/s cov ft result
for t in "${TARGETS[@]}"; do
  corpus="$B/corpus/$t" artifacts="$B/artifacts/$t" log="$B/logs/$t.log"
  mkdir -p "$corpus" "$artifacts" "$B/logs"
  cp -n tests/fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  dict=()
  [ -f "tests/fuzz/$t.dict" ] && dict=(-dict="tests/fuzz/$t.dict")
  start=$(date +%s)
  rc=0
  seed=()
  [ -n "${AEROGRASP_FUZZ_SEED:-}" ] && seed=(-seed="$AEROGRASP_FUZZ_SEED")
  "$B/fuzz/$t" "$corpus" "${dict[@]}" "${seed[@]}" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb=2048 \
    -timeout=10 -print_final_stats=1 -artifact_prefix="$artifacts/" >"$log" 2>&1 || rc=$?
  elapsed=$(( $(date +%s) - start ))
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  status=$(grep -E '^#[0-9]+.* cov: [0-9]+ ft: [0-9]+' "$log" | tail -1 || true)
  cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$status")
  ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$status")
  if [ -z "$execs" ]; then execs=$(sed -nE 's/^#([0-9]+).*/\1/p' <<<"$status"); fi
  result=ok
  if [ "$rc" -ne 0 ]; then
    found=1
    kind=$(grep -oE "throwing an instance of '[^']*'|ERROR: (libFuzzer|AddressSanitizer|LeakSanitizer): [a-z -]+|runtime error: [a-z -]+|fuzz_options: [^:]*" "$log" | head -1 || true)
    artefact=$(sed -nE 's/.*Test unit written to (.*)$/\1/p' "$log" | tail -1)
    result="FOUND ${kind:-exit $rc}${artefact:+ -> $artefact} (see $log)"
  fi
  printf '%-20s %8s %12s %9s %7s %7s  %s\n' "$t" "$elapsed" "${execs:--}" "${rate:--}" \
    "${cov:--}" "${ft:--}" "$result"
done
exit "$found"
