#!/usr/bin/env bash
# The C++ test suite under AddressSanitizer + UndefinedBehaviorSanitizer
# (-DAEROPILOT_SANITIZE=ON) in its own build tree. Any ASan report, UBSan
# report or leak fails the run. About 10-15 min from scratch on 2 cores
# (most of it compiling); incremental runs take about a minute.
#
#   tools/ci/sanitize.sh [BUILD_DIR] [-- extra ctest arguments]
#
# BUILD_DIR defaults to build-asan. Environment: JOBS (default nproc),
# AEROPILOT_CC / AEROPILOT_CXX to pick the compiler (default: the system c++),
# TARGETS (space-separated C++ test targets to build instead of everything;
# only their tests run: ctest skips the *_NOT_BUILT placeholders of the
# others and the Python tests, which need binaries a subset may not build), e.g.
#   TARGETS="access_control_test env_server_access_test" tools/ci/sanitize.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
build_dir="build-asan"
if [[ $# -gt 0 && "$1" != "--" ]]; then build_dir="$1"; shift; fi
[[ "${1:-}" == "--" ]] && shift
jobs="${JOBS:-$(nproc)}"

compilers=()
command -v ccache >/dev/null && compilers+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"  # another clone hits the cache
[[ -n "${AEROPILOT_CC:-}" ]] && compilers+=("-DCMAKE_C_COMPILER=${AEROPILOT_CC}")
[[ -n "${AEROPILOT_CXX:-}" ]] && compilers+=("-DCMAKE_CXX_COMPILER=${AEROPILOT_CXX}")

# RelWithDebInfo: optimised enough to keep the suite fast, with line numbers
# in the reports. Benchmarks are not tests: skip them here.
cmake -S . -B "$build_dir" -DAEROPILOT_SANITIZE=ON -DAEROPILOT_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAEROPILOT_MARCH= "${compilers[@]}"
if [[ -n "${TARGETS:-}" ]]; then
  # shellcheck disable=SC2086  # a list of target names
  cmake --build "$build_dir" -j"$jobs" --target ${TARGETS}
else
  cmake --build "$build_dir" -j"$jobs"
fi

# halt_on_error: the first finding fails the test that caused it.
# detect_leaks: LeakSanitizer runs at exit of every test binary.
# gRPC keeps a few process-lifetime singletons; suppressions live beside this
# script, each with the reason it is not ours to fix.
here="$PWD/tools/ci"
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_leaks=1:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$here/ubsan.supp"
export LSAN_OPTIONS="suppressions=$here/lsan.supp:print_suppressions=0"
# The hostile-client tests (tests/hostile) hold servers to the manifests'
# memory limits; ASan's shadow, redzones and quarantine change a process's
# memory by design, so they run on the release build only (tools/test.sh).
subset=(-E "^hostile_")
[[ -n "${TARGETS:-}" ]] && subset=(-E "_NOT_BUILT|^python_|^hostile_")
(cd "$build_dir" && ctest --output-on-failure -j"$jobs" --timeout 600 "${subset[@]}" "$@")
