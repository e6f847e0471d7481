#!/usr/bin/env bash
# Builds every libFuzzer target (clang, ASan+UBSan) in build-fuzz/ and runs each for N seconds
# (default 20) from the seed corpus under tests/fuzz/corpus/<name>/ when there is one.
# A crash fails the script and leaves the reproducer in build-fuzz/crashes/.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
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
  mkdir -p "$corpus"
  seeds="tests/fuzz/corpus/${t#fuzz_}"
  [ -d "$seeds" ] || seeds=""
  echo "=== $t: ${seconds}s"
  "$exe" -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048 \
    -artifact_prefix=build-fuzz/crashes/"$t"- "$corpus" $seeds 2>&1 | tail -2
done
echo "fuzz: ${#targets[@]} targets ran ${seconds}s each without a crash"
