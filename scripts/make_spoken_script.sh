#!/usr/bin/env bash
# Makes the spoken script of the bundled wear cycle: the wake word and "scan", a pause for the
# 20 s spin, then "find a chair" and "obstacles", each after the wake word. espeak-ng speaks,
# sox assembles at 16 kHz mono over a faint noise floor (pure digital silence is not what a
# headset microphone hears, and it hurts recognition). Deterministic.
# Usage: scripts/make_spoken_script.sh OUT.wav [WAKE_PHRASE] [SCAN_PAUSE_S]
set -euo pipefail
out=$1
wake=${2:-hida}
scan_pause=${3:-26}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
say() {  # text file
  espeak-ng -v en-us -s 175 -w "$tmp/raw.wav" "$1"
  sox -q -R -D "$tmp/raw.wav" -r 16000 -c 1 -b 16 "$2"
}
gap() {  # seconds file
  sox -q -R -D -n -r 16000 -c 1 -b 16 "$2" trim 0 "$1"
}
say "$wake" "$tmp/wake.wav"
say "scan" "$tmp/start.wav"
say "find a chair" "$tmp/find.wav"
say "obstacles" "$tmp/obstacles.wav"
gap 0.8 "$tmp/g08.wav"
gap 1.0 "$tmp/g10.wav"
gap 7 "$tmp/g7.wav"
gap "$scan_pause" "$tmp/gscan.wav"
sox -q -R -D "$tmp/g08.wav" "$tmp/wake.wav" "$tmp/g10.wav" "$tmp/start.wav" "$tmp/gscan.wav" \
       "$tmp/wake.wav" "$tmp/g10.wav" "$tmp/find.wav" "$tmp/g7.wav" \
       "$tmp/wake.wav" "$tmp/g10.wav" "$tmp/obstacles.wav" "$tmp/g7.wav" "$tmp/speech.wav"
# Noise floor about 34 dB below full scale (a headset microphone's), from a fixed seed.
len=$(soxi -D "$tmp/speech.wav")
sox -q -R -D -n -r 16000 -c 1 -b 16 "$tmp/noise.wav" synth "$len" whitenoise vol 0.02
sox -q -R -D -m "$tmp/speech.wav" "$tmp/noise.wav" -b 16 "$out"
