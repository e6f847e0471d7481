#!/usr/bin/env bash
# Soak: N scan cycles (default 200) in one hidad process, driven through hidactl, replaying a
# short simulated spin as fast as it is tracked. Prints RSS per cycle and ends with goal lines:
# peak RSS <= 600 MB, growth from cycle 10 to the last <= 5 %.
# Usage: scripts/soak.sh [CYCLES] [BUILD_DIR]   (a build with -DHIDA_SANITIZE=address runs
# LeakSanitizer over the whole soak when hidad exits; HIDA_TOOL=build/src/apps/hida makes the
# recording with another build's `hida`, so a sanitizer build needs only hidad and hidactl;
# HIDA_SOAK_CYCLE_S is how long one cycle may take, default 60 s)
set -euo pipefail
cd "$(dirname "$0")/.."
cycles=${1:-200}
build=${2:-build}
work=$(mktemp -d /tmp/hida-soak.XXXXXX)
trap 'kill $pid 2>/dev/null || true; rm -rf "$work"' EXIT
"${HIDA_TOOL:-$build/src/apps/hida}" sim --seed 7 --duration 4 --out "$work/rec" >/dev/null
printf 'voice:\n  capture_device: "null"\ndaemon:\n  max_saved_scans: 5\nperception:\n  model: %s\n' \
  "$PWD/models/hida-ddunet-s.safetensors" > "$work/hida.yaml"
"$build/src/apps/hidad/hidad" --config "$work/hida.yaml" --replay "$work/rec" --replay-fast \
  --audio-out "$work/out" --state-dir "$work/state" --socket "$work/ctl.sock" 2> "$work/log" &
pid=$!
ctl() { "$build/src/apps/hidactl/hidactl" --socket "$work/ctl.sock" "$@"; }
for _ in $(seq 100); do ctl status >/dev/null 2>&1 && break; sleep 0.1; done
rss() { awk '/VmRSS/ {print $2}' /proc/$pid/status; }
rss10=0 rss_half=0
for i in $(seq "$cycles"); do
  ctl say start >/dev/null
  deadline=$((SECONDS + ${HIDA_SOAK_CYCLE_S:-60}))   # a sanitizer build needs several times longer
  while [ $SECONDS -lt $deadline ]; do
    st=$(ctl status 2>/dev/null) || st=""   # a busy daemon may miss one poll
    state=$(echo "$st" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
    # sample when the cycle is over: answered, and the perception worker done saving
    [ "$state" = ready ] && echo "$st" | grep -q '"perception_busy":false' && break
    sleep 0.1
  done
  [ "$state" = ready ] || { echo "cycle $i did not finish (state $state)"; grep -v "tracking: lost" "$work/log" | tail -20; exit 1; }
  r=$(rss)
  [ "$i" -eq 10 ] && rss10=$r
  [ "$i" -eq $((cycles / 2)) ] && rss_half=$r
  # --replay-fast hands the tracker every frame, so the cycles are (nearly) the same scan; each
  # one's size is printed because the resident size follows the heap's high-water mark (daemon.cpp
  # keeps a scan's working memory for the next one).
  scan=$(ls -t "$work/state/scans" | head -1)
  size=$(/usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1]))
print("frames %3d  points %6d" % (d["frames"], d["points"]))' "$work/state/scans/$scan/summary.json" 2>/dev/null) ||
    size="(no summary)"
  printf 'cycle %3d  rss %6.1f MB  %s\n' "$i" "$(echo "$r / 1024" | bc -l)" "$size"
done
peak=$(awk '/VmHWM/ {print $2}' /proc/$pid/status)
last=$(rss)
kill -TERM $pid
wait $pid || { echo "hidad exited with an error (LeakSanitizer?)"; tail -40 "$work/log"; exit 1; }
# A short run (the test command's sanitizer soak) checks that cycles finish and nothing leaks;
# the memory goals need a long run of a Release build.
[ "$cycles" -ge 10 ] || { echo "soak: $cycles cycles finished, hidad exited cleanly"; exit 0; }
peak_mb=$(echo "$peak / 1024" | bc -l)
printf 'goal soak_peak_rss: %.0f MB (target <= 600) %s\n' "$peak_mb" "$(echo "$peak_mb <= 600" | bc -l | sed 's/1/ok/;s/0/short/')"
if [ "$rss10" -gt 0 ]; then
  growth=$(echo "100 * ($last - $rss10) / $rss10" | bc -l)
  # A leak keeps growing; the heap settling after warm-up does not: the second half tells them apart.
  printf 'rss growth over the second half (cycles %d to %d): %.1f %%\n' "$((cycles / 2))" "$cycles" \
    "$(echo "100 * ($last - $rss_half) / $rss_half" | bc -l)"
  printf 'goal soak_rss_growth_10_to_%d: %.1f %% (target <= 5) %s\n' "$cycles" "$growth" "$(echo "$growth <= 5" | bc -l | sed 's/1/ok/;s/0/short/')"
fi
