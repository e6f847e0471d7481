#!/usr/bin/env bash
# Fails, naming each file, when a C++ source differs from what clang-format makes of it
# (.clang-format at the top). Fix with: clang-format -i FILE.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-format >/dev/null ||
  { echo "clang-format is missing: run scripts/install-deps.sh" >&2; exit 1; }
mapfile -t sources < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.c' | grep -v '^third_party/')
((${#sources[@]})) || { echo "no C++ sources found (not a git checkout?)" >&2; exit 1; }
# clang-format names each file and line that would change.
if ! clang-format --dry-run -Werror "${sources[@]}"; then
  echo "not formatted: clang-format -i the files above" >&2
  exit 1
fi
echo "${#sources[@]} sources formatted"
