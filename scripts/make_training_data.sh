#!/bin/bash
# Simulated training / evaluation rooms for HIDA's network (models/train.py, models/MODEL_CARD.md).
#
#   scripts/make_training_data.sh FIRST LAST [OUT_DIR]       e.g. 1000 1999 (training)
#                                                                 5000 5019 (held out)
# For each seed, `hida sim --seed N` simulates an L515 doorway spin (640x480, noise on) in the
# room of that seed and fuses the frames with the ground-truth poses into the labelled 2 cm map
# scan.ply (noise, holes and partial views included: what perception sees). Only scan.ply and
# objects.json are kept (the frames are deleted); then the room is cached as scan.npz.
# Already finished rooms are skipped, so the script can be stopped and rerun.
#
# Environment: HIDA (the hida binary; default build-model/src/apps/hida/hida, built here if
# missing), SIM_ARGS (extra `hida sim` options, default "--duration 12"), NICE (default 10).
# Seeds 5000-5019 are the held-out evaluation rooms and seed 1 is the demo room: models/train.py
# refuses to train on them; keep them in a separate OUT_DIR (default models/train-data/heldout/ for
# seeds >= 5000, else models/train-data/).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
first=${1:?usage: make_training_data.sh FIRST LAST [OUT_DIR]}
last=${2:?usage: make_training_data.sh FIRST LAST [OUT_DIR]}
if [ "$first" -ge 5000 ]; then default_out="$root/models/train-data/heldout"; else default_out="$root/models/train-data"; fi
out=${3:-$default_out}
hida=${HIDA:-$root/build-model/src/apps/hida/hida}
sim_args=${SIM_ARGS:---duration 12}
nice_level=${NICE:-10}

if [ ! -x "$hida" ]; then
  cmake -S "$root" -B "$root/build-model" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  nice -n "$nice_level" cmake --build "$root/build-model" --target hida -j2
fi
mkdir -p "$out"
for seed in $(seq "$first" "$last"); do
  dir="$out/room$(printf %05d "$seed")"
  [ -f "$dir/scan.npz" ] && continue
  start=$(date +%s)
  rm -rf "$dir.tmp"
  # shellcheck disable=SC2086
  nice -n "$nice_level" "$hida" sim --seed "$seed" --out "$dir.tmp" $sim_args >"$out/sim.log" 2>&1 \
    || { echo "seed $seed: hida sim failed (see $out/sim.log)" >&2; cat "$out/sim.log" >&2; exit 1; }
  mkdir -p "$dir"
  mv "$dir.tmp/scan.ply" "$dir.tmp/objects.json" "$dir/"
  rm -rf "$dir.tmp"
  nice -n "$nice_level" /usr/bin/python3 -c "import sys; sys.path.insert(0, '$root'); \
from models import dataset; r = dataset.load_room('$dir'); print(len(r['xyz']), 'points')" \
    >"$dir/points.txt"
  echo "seed $seed: $(cat "$dir/points.txt"), $(( $(date +%s) - start )) s"
done
