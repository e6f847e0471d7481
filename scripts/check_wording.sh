#!/usr/bin/env bash
# Every sentence the wearer hears is composed in src/wording (hida::wording), so that one person
# can review them all. This lists sentence-like string literals ("Capital ... ." / "?" / "!")
# anywhere else under src/ that are not a comment, a log line, an error, or console output of a
# tool (help texts, printf): those are the places a spoken sentence could hide. Exit 1 if any.
set -euo pipefail
cd "$(dirname "$0")/.."
found=$(git ls-files 'src/*.cpp' 'src/*.hpp' | grep -v '^src/wording/' |
  xargs grep -nE '"[A-Z][a-z][^"]*[.?!]"' |
  grep -vE '^[^:]+:[0-9]+:\s*//|//[^"]*"[A-Z][a-z][^"]*[.?!]"' |
  grep -vE 'log::|fail\(|Error\(|throw |CLI::App|add_option|add_flag|printf|std::cerr|std::cout' || true)
if [ -n "$found" ]; then
  echo "spoken sentences outside src/wording (move them into hida::wording):"
  echo "$found"
  exit 1
fi
