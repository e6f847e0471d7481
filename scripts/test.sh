#!/usr/bin/env bash
# README command 2: install what is missing, build, and run the whole test suite (CTest +
# GoogleTest) three ways: a normal Release build, the whole suite again under AddressSanitizer +
# UndefinedBehaviorSanitizer, and the thread tests (CTest label `threads`) under
# ThreadSanitizer, then a short libFuzzer run of every parser. HIDA_QUICK=1 runs the first only.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc)
# Reuse compiled objects across clones (CI builds a fresh clone in another folder).
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1 CCACHE_SLOPPINESS=time_macros
summary=()

run_suite() {  # name build-dir ctest-args cmake-args...
  local name=$1 dir=$2 ctest_args=$3
  shift 3
  echo "=== $name: configure + build ($dir)"
  cmake -S . -B "$dir" -G Ninja "$@" >/dev/null
  cmake --build "$dir" -j"$jobs"
  echo "=== $name: tests"
  # shellcheck disable=SC2086
  ctest --test-dir "$dir" -j"$jobs" --output-on-failure --timeout 900 $ctest_args
  summary+=("$name: passed")
}

run_suite "release" "${HIDA_BUILD_DIR:-build}" "" -DCMAKE_BUILD_TYPE=Release
if [ "${HIDA_QUICK:-0}" != 1 ]; then
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  run_suite "asan+ubsan" build-asan "-LE nosan" -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DHIDA_SANITIZE=address;undefined"
  export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
  run_suite "tsan" build-tsan "-L threads" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHIDA_SANITIZE=thread
  if [ -x scripts/fuzz.sh ]; then
    bash scripts/fuzz.sh 20
    summary+=("fuzz: passed")
  fi
fi
printf '%s\n' "${summary[@]}"
