#!/usr/bin/env bash
# The main job on the bundled default: the whole wear cycle, replayed. A simulated L515 doorway
# spin in a furnished office (seed 7, deterministic) and a spoken script (wake word,
# "start", the spin, "find a chair", "obstacles") go through hidad exactly as a camera and a
# microphone would; what HIDA says is written as speech.wav and transcript.txt.
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=$1
out=$2
hida="$build/src/apps/hida"
hidad="$build/src/apps/hidad/hidad"
mkdir -p "$out"

if [ ! -f "$out/recording/objects.json" ]; then
  echo "== hida sim: a furnished room and a 20 s doorway spin (seed 7) -> $out/recording"
  "$hida" sim --seed 7 --out "$out/recording"
fi
echo "== the recording:"
"$hida" replay "$out/recording" | sed 's/^/   /'
bash scripts/make_spoken_script.sh "$out/script.wav" "$(sed -n 's/^  wake_phrase: *\([^#]*[^ #]\) *#.*/\1/p' config/hida.yaml)"

cat > "$out/hida.yaml" <<YAML
perception:
  model: $PWD/models/hida-ddunet-s.safetensors
daemon:
  log_level: info
YAML
rm -rf "$out/state" "$out/speech"
echo "== hidad: replaying the wear cycle (about 50 s, in real time)"
"$hidad" --config "$out/hida.yaml" --replay "$out/recording" --audio-in "$out/script.wav" \
  --audio-out "$out/speech" --state-dir "$out/state" --socket "$out/control.sock" --exit-when-done \
  2> "$out/hidad.log"
grep -E 'scan: |perception: PRE|timing:|voice: (wake|command)' "$out/hidad.log" | sed 's/^/   /'
echo "== what HIDA said (seconds since start, words): $out/speech/transcript.txt, speech.wav"
sed 's/^/   /' "$out/speech/transcript.txt"
echo "== the saved scan: labelled cloud, top view, summary, trajectory"
ls -l "$out"/state/scans/*/ | sed 's/^/   /'
