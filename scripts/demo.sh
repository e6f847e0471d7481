#!/usr/bin/env bash
# The main job on the bundled default: simulate a 20 s doorway spin in a furnished room
# (seed 1), then run each pipeline stage the build has on it and print what it produced.
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=$1
out=$2
hida="$build/src/apps/hida"
have() { "$hida" --help | grep -q "^  $1 "; }
mkdir -p "$out"

echo "== hida sim: a furnished room, a 20 s doorway spin (seed 1) -> $out/scan"
"$hida" sim --seed 1 --out "$out/scan"
if have replay; then
  echo "== hida replay: what the recording holds"
  "$hida" replay "$out/scan"
fi
map="$out/scan/scan.ply"
if have track; then
  echo "== hida track: in-house odometry + mapping"
  "$hida" track "$out/scan" --out "$out/trajectory.txt" --map "$out/map.ply"
  map="$out/map.ply"
fi
scene="$out/scan/scan.ply"
if have segment && [ -f models/hida-ddunet-s.safetensors ]; then
  echo "== hida segment: instances from the map"
  "$hida" segment "$map" --model models/hida-ddunet-s.safetensors --out "$out/segment" --timing
  scene="$out/segment/$(basename "${map%.ply}")_labelled.ply"
  [ -f "$scene" ] || scene="$out/scan/scan.ply"
fi
if have guide; then
  echo "== hida guide: what the wearer would hear (ground-truth labels where no model ran)"
  "$hida" guide "$scene" --pose 0,0,0 --ask "obstacles" --png "$out/topview.png"
  "$hida" guide "$scene" --pose 0,0,0 --ask "find a chair"
fi
echo "== outputs in $out"
