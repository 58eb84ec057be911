#!/usr/bin/env bash
# Builds the libFuzzer targets in fuzz/ with Debian's clang
# (-fsanitize=fuzzer,address,undefined; apt-get install -y clang
# libclang-rt-14-dev) and runs each for a bounded time from its committed seed
# corpus. Any crash, sanitizer report, leak, timeout or broken invariant fails
# the run and leaves the reproducer in BUILD_DIR/artifacts/<target>/.
#
#   tools/ci/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]
#
# SECONDS_PER_TARGET defaults to 30. Environment: BUILD_DIR (default
# build-fuzz), JOBS (default nproc), CLANGXX (default clang++).
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${1:-30}"
[[ $# -gt 0 ]] && shift
build_dir="${BUILD_DIR:-build-fuzz}"
jobs="${JOBS:-$(nproc)}"
all_targets=(episode_fuzzer env_request_fuzzer checkpoint_fuzzer)
# Per target: the memory bound it runs under and the longest input. The
# checkpoint decoder must hold no more than a small multiple of its input, so
# its fuzzer fails on any single allocation over 64 MiB (-malloc_limit_mb) and
# on 512 MiB of RSS, with inputs as large as a real checkpoint (about 20 KB).
declare -A memory_flags=(
  [episode_fuzzer]="-rss_limit_mb=2048"
  [env_request_fuzzer]="-rss_limit_mb=2048"
  [checkpoint_fuzzer]="-rss_limit_mb=512 -malloc_limit_mb=64"
)
declare -A max_len=([checkpoint_fuzzer]=65536)
# Seeds beyond fuzz/corpus/<target>: the shipped checkpoints.
declare -A extra_seeds=([checkpoint_fuzzer]="tests/data/checkpoints docs/data/policies")
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=("${all_targets[@]}")

# Everything is built with coverage instrumentation and the sanitizers, so the
# fuzzer sees (and checks) the library code, not just the harness.
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"  # another clone hits the cache
cmake -S . -B "$build_dir" "${launcher[@]}" \
  -DCMAKE_CXX_COMPILER="${CLANGXX:-clang++}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS="$flags" -DAEROPILOT_MARCH= \
  -DAEROPILOT_BUILD_FUZZ=ON -DAEROPILOT_BUILD_TESTS=OFF -DAEROPILOT_BUILD_BENCH=OFF >/dev/null
defined="$(cmake --build "$build_dir" --target help)"
available=()
for t in "${targets[@]}"; do
  # A target whose sources are not in this checkout yet is skipped, loudly.
  if grep -qx "\.\.\. $t" <<<"$defined"; then
    available+=("$t")
  else
    echo "fuzz.sh: target $t is not defined; skipped" >&2
  fi
done
if [[ ${#available[@]} -eq 0 ]]; then
  echo "fuzz.sh: no fuzz target to run" >&2
  exit 1
fi
cmake --build "$build_dir" -j"$jobs" --target "${available[@]}"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
status=0
for t in "${available[@]}"; do
  seeds="fuzz/corpus/$t"
  work="$build_dir/corpus/$t"        # grows during the run; not committed
  artifacts="$build_dir/artifacts/$t/"
  mkdir -p "$work" "$artifacts"
  echo "== $t: ${seconds}s from $seeds"
  # shellcheck disable=SC2086  # the flag and seed lists split on purpose
  if ! "$build_dir/bin/$t" -max_total_time="$seconds" -timeout=10 ${memory_flags[$t]} \
      -max_len="${max_len[$t]:-4096}" -print_final_stats=1 -artifact_prefix="$artifacts" \
      "$work" "$seeds" ${extra_seeds[$t]:-} 2>"$build_dir/$t.log"; then
    echo "fuzz.sh: $t FAILED; reproducer in $artifacts, log $build_dir/$t.log" >&2
    tail -n 60 "$build_dir/$t.log" >&2
    status=1
  else
    grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+.*DONE)" \
      "$build_dir/$t.log" || true
  fi
done
exit $status
