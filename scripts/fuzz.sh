#!/usr/bin/env bash
# Builds every libFuzzer target (clang, ASan+UBSan) in build-fuzz/ and runs each for RUNS inputs
# (default 20000) from the seed corpus under tests/fuzz/corpus/<name>/ when there is one.
# Seed 1 and a fresh working corpus make the run reproducible: CI replays exactly the inputs a
# developer's run tried. `scripts/fuzz.sh 0 SECONDS` explores for SECONDS per target instead.
# A crash fails the script and leaves the reproducer in build-fuzz/crashes/.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20000}
seconds=${2:-0}
export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DHIDA_BUILD_FUZZERS=ON -DHIDA_BUILD_TESTS=ON >/dev/null
mapfile -t targets < <(ninja -C build-fuzz -t targets all | sed -n 's/^\(fuzz_[a-z0-9_]*\): phony$/\1/p' | sort -u)
[ ${#targets[@]} -gt 0 ] || { echo "no fuzz targets"; exit 1; }
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]}"
mkdir -p build-fuzz/crashes
for t in "${targets[@]}"; do
  exe=$(find build-fuzz -type f -name "$t" -perm -u+x | head -1)
  corpus="build-fuzz/corpus/${t#fuzz_}"
  rm -rf "$corpus"
  mkdir -p "$corpus"
  seeds="tests/fuzz/corpus/${t#fuzz_}"
  [ -d "$seeds" ] || seeds=""
  if [ "$runs" -gt 0 ]; then limit=(-seed=1 -runs="$runs"); else limit=(-max_total_time="$seconds"); fi
  echo "=== $t: ${limit[*]}"
  "$exe" "${limit[@]}" -max_len=65536 -rss_limit_mb=2048 \
    -artifact_prefix=build-fuzz/crashes/"$t"- "$corpus" $seeds 2>&1 | tail -2
done
echo "fuzz: ${#targets[@]} targets ran (${limit[*]}) without a crash"
