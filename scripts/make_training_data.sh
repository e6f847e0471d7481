#!/bin/bash
# Simulated training / evaluation rooms for HIDA's network (models/train.py, models/MODEL_CARD.md).
#
#   scripts/make_training_data.sh FIRST LAST [OUT_DIR]       e.g. 1000 1999 (training)
#                                                                 5000 5019 (held out)
# For each seed: the room of that seed, an L515 doorway spin (640x480, noise on, SIM_DURATION
# seconds, default 8) and the labelled 2 cm map fused from it with the ground-truth poses
# (hida::sim::fuse_ground_truth, the scan.ply of `hida sim`: noise, holes and partial views
# included -- what perception sees), made by models/tools/sim_scan.cpp, which renders only the
# frames the fusion uses and writes no frames. Each room is cached as scan.npz for training.
# Finished rooms are skipped, so the script can be stopped and rerun.
#
# With TRACKED=1 the map is the one the daemon segments instead: every frame through HIDA's own
# tracker, labels from the ground-truth map (sim_scan --tracked; OUT_DIR must then be given).
#
# With KINDS (e.g. KINDS=bathroom,kitchen) only the seeds whose room is of one of those kinds are
# made (sim_scan SEED --kind): more rooms of the classes a kind holds (toilet, sink, bathtub;
# counter, refrigerator) without rendering the others.
#
# Seeds 5000-5019 are the held-out evaluation rooms and seed 1 is the demo room: models/train.py
# refuses to train on them. OUT_DIR defaults to models/train-data/heldout/ for seeds >= 5000,
# else models/train-data/ (both git-ignored). Environment: BUILD (build tree with hida_sim,
# default build-model), SIM_DURATION, NICE (default 10), TRACKED, KINDS, CATALOGUE (1: Sweet Home
# 3D's furniture and clutter, every third room a walk-through; needs sweethome3d and
# sweethome3d-furniture).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
first=${1:?usage: make_training_data.sh FIRST LAST [OUT_DIR]}
last=${2:?usage: make_training_data.sh FIRST LAST [OUT_DIR]}
if [ "$first" -ge 5000 ]; then default_out="$root/models/train-data/heldout"; else default_out="$root/models/train-data"; fi
out=${3:-$default_out}
build=${BUILD:-$root/build-model}
duration=${SIM_DURATION:-8}
nice_level=${NICE:-10}
tracked_flag=$([ "${TRACKED:-0}" = 1 ] && echo --tracked || true)
catalogue_flag=$([ "${CATALOGUE:-0}" = 1 ] && echo --catalogue || true)

tool="$build/sim_scan"
if [ ! -x "$tool" ] || [ "$root/models/tools/sim_scan.cpp" -nt "$tool" ]; then
  [ -f "$build/build.ninja" ] || cmake -S "$root" -B "$build" -G Ninja -DHIDA_BUILD_TESTS=OFF >/dev/null
  nice -n "$nice_level" cmake --build "$build" --target hida_sim hida_sensor hida_tracking hida_core -j2
  nice -n "$nice_level" g++ -std=c++20 -O2 -Wall -Wextra -I"$root/include" -I/usr/include/eigen3 \
    "$root/models/tools/sim_scan.cpp" "$build/src/sim/libhida_sim.a" "$build/src/tracking/libhida_tracking.a" \
    "$build/src/sensor/libhida_sensor.a" "$build/src/core/libhida_core.a" \
    -lpng -llz4 -lz -lbz2 -ljpeg -lusb-1.0 -lzip -lpthread -o "$tool"
fi
mkdir -p "$out"
for seed in $(seq "$first" "$last"); do
  dir="$out/room$(printf %05d "$seed")"
  [ -f "$dir/scan.npz" ] && continue
  if [ -n "${KINDS:-}" ]; then
    case ",$KINDS," in *",$("$tool" "$seed" --kind $catalogue_flag),"*) ;; *) continue ;; esac
  fi
  start=$(date +%s)
  # With catalogue furniture every third room is a walk through it, not a doorway spin: the
  # wearer's own captures see whole objects and their tops.
  path_flag=""
  if [ -n "$catalogue_flag" ] && [ $((seed % 3)) = 0 ]; then path_flag=--walk; fi
  nice -n "$nice_level" "$tool" "$seed" "$dir" "$duration" $tracked_flag $catalogue_flag $path_flag
  nice -n "$nice_level" /usr/bin/python3 -c "import sys; sys.path.insert(0, '$root')
from models import dataset; dataset.load_room('$dir')"
  echo "  $(( $(date +%s) - start )) s"
done
