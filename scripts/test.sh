#!/usr/bin/env bash
# README command 2: install what is missing, build, and run the whole test suite (CTest +
# GoogleTest) in a Release build whose warnings are errors (HIDA_WERROR), then the thread tests
# (CTest label `threads`) again under ThreadSanitizer, building only their executables, then the
# whole suite again under AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer on), then a
# reproducible libFuzzer run of every parser (seed 1, HIDA_FUZZ_RUNS inputs each, default 20000).
#   HIDA_QUICK=1   the Release suite only
#   HIDA_ASAN=0    skip the AddressSanitizer suite (the longest part)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
jobs=$(nproc)
# Reuse compiled objects across clones (CI builds a fresh clone in another folder).
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1 CCACHE_SLOPPINESS=time_macros
release=${HIDA_BUILD_DIR:-build}

echo "=== release: configure + build ($release)"
cmake -S . -B "$release" -G Ninja -DCMAKE_BUILD_TYPE=Release -DHIDA_WERROR=ON >/dev/null
cmake --build "$release" -j"$jobs"
echo "=== release: tests"
ctest --test-dir "$release" -j"$jobs" --output-on-failure --timeout 900
[ "${HIDA_QUICK:-0}" = 1 ] && exit 0

echo "=== tsan: the thread tests under ThreadSanitizer (build-tsan)"
mapfile -t thread_tests < <(ctest --test-dir "$release" -L threads --show-only=json-v1 |
  /usr/bin/python3 -c 'import json, os, sys
print("\n".join(sorted({os.path.basename(t["command"][0]) for t in json.load(sys.stdin)["tests"] if t.get("command")})))')
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHIDA_SANITIZE=thread >/dev/null
cmake --build build-tsan -j"$jobs" --target "${thread_tests[@]}"
TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
  ctest --test-dir build-tsan -L threads -j"$jobs" --output-on-failure --timeout 900

if [ "${HIDA_ASAN:-1}" = 1 ]; then
  echo "=== asan+ubsan: the whole suite (build-asan)"
  # -O1, as the sanitizers' documentation advises (usable speed, whole stacks); NDEBUG as in
  # Release, so the code under test is the shipped code.
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    "-DHIDA_SANITIZE=address;undefined" >/dev/null
  cmake --build build-asan -j"$jobs"
  # Not the end-to-end tests (label e2e): they hold the daemon to real-time deadlines (a scan
  # processed within 30 s, SIGTERM obeyed within 2 s) that a 5-10x slower sanitized daemon misses
  # on 2 cores. The whole daemon runs under the sanitizers instead in three soak cycles (scan,
  # segment, save, answer over hidactl; LeakSanitizer when it exits): about a minute.
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan -j"$jobs" --output-on-failure --timeout 1800 -LE e2e
  echo "=== asan+ubsan: hidad, three soak cycles"
  HIDA_TOOL=build/src/apps/hida HIDA_SOAK_CYCLE_S=300 ASAN_OPTIONS=detect_leaks=1 \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 bash scripts/soak.sh 3 build-asan
fi
echo "=== fuzz: every parser, ${HIDA_FUZZ_RUNS:-20000} inputs each (build-fuzz)"
bash scripts/fuzz.sh "${HIDA_FUZZ_RUNS:-20000}"
