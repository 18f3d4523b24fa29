#!/usr/bin/env bash
# Sanitizer CI run: configures build-asan/ (AddressSanitizer + UndefinedBehaviorSanitizer, -O1 -g1,
# Ninja, ccache, GUI and tests on), builds it and runs every test under a virtual X server.
# The tests that run the `aerograsp` binary run the sanitized one. Extra arguments go to ctest,
# e.g. `scripts/test_sanitized.sh -R studio`. Leak reports from the system libraries (Qt, VTK,
# Mesa, fontconfig, ...) are suppressed by scripts/sanitizer/lsan.supp; leaks with a project
# frame on the stack still fail the test. The Python module is left out: an instrumented extension
# cannot be loaded into the uninstrumented system interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
bash scripts/setup.sh
if [ ! -f build-asan/build.ninja ]; then
  cmake -S . -B build-asan -G Ninja \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DAEROGRASP_SANITIZE=address,undefined \
    -DAEROGRASP_BUILD_GUI=ON -DAEROGRASP_BUILD_TESTS=ON -DAEROGRASP_BUILD_PYTHON=OFF
fi
ninja -C build-asan -j "${AEROGRASP_JOBS:-$(nproc)}"
# No strict_string_checks: libxkbcommon-x11 strndup()s unterminated buffers (legal) at Qt start.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:print_stacktrace=1:detect_stack_use_after_return=0:check_initialization_order=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:report_error_type=1:${UBSAN_OPTIONS:-}"
export LSAN_OPTIONS="suppressions=${root}/scripts/sanitizer/lsan.supp:print_suppressions=0:${LSAN_OPTIONS:-}"
cd build-asan
exec xvfb-run -a -s "-screen 0 1600x1200x24" ctest --output-on-failure -j "${AEROGRASP_TEST_JOBS:-2}" "$@"
