#!/usr/bin/env bash
# Fault soak: N replayed scan cycles (default 50) in one hidad, driven through hidactl, with a
# fault injected at random cycles: the camera dropping out mid-scan (the depth folder gone for a
# second), a recording cut short (a depth PNG truncated), a control client trickling one byte a
# second, SIGHUP with a bad config, and a full disk (the state folder on a small tmpfs filled up;
# needs root, else that fault is left out and said so). A poller asks for status every 0.5 s
# throughout. Ends with goal lines: cycles completed, faults injected, the worst status latency
# (target <= 5 s), and scans lost (reported saved, then missing without being pruned; target 0).
# Usage: scripts/fault_soak.sh [CYCLES] [BUILD_DIR] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
cycles=${1:-50}
build=${2:-build}
seed=${3:-$RANDOM}
RANDOM=$seed
work=$(mktemp -d /tmp/hida-fault-soak.XXXXXX)
pid=0 poller=0 tmpfs=0
cleanup() {
  [ "$poller" -gt 0 ] && kill "$poller" 2>/dev/null || true
  [ "$pid" -gt 0 ] && kill "$pid" 2>/dev/null || true
  [ "$tmpfs" -eq 1 ] && umount "$work/state" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
hidactl=$build/src/apps/hidactl/hidactl
ctl() { "$hidactl" --socket "$work/ctl.sock" --timeout 10 "$@"; }

"${HIDA_TOOL:-$build/src/apps/hida}" sim --seed 7 --duration 4 --out "$work/rec" >/dev/null
good_config() {
  printf 'voice:\n  capture_device: "null"\nsensor:\n  reconnect_max_s: 0.5\ndaemon:\n  max_saved_scans: 5\n  log_level: info\nperception:\n  model: %s\n' \
    "$PWD/models/hida-ddunet-s.safetensors" > "$work/hida.yaml"
}
good_config
mkdir -p "$work/state"
kinds="dropout truncated trickle sighup"
if [ "$(id -u)" -eq 0 ] && mount -t tmpfs -o size=64m hida-soak "$work/state" 2>/dev/null; then
  tmpfs=1
  kinds="$kinds diskfull"
else
  echo "fault soak: not root, no full-disk fault (the state folder needs its own small tmpfs)"
fi
"$build/src/apps/hidad/hidad" --config "$work/hida.yaml" --replay "$work/rec" --replay-fast \
  --audio-out "$work/out" --state-dir "$work/state" --socket "$work/ctl.sock" 2> "$work/log" &
pid=$!
for _ in $(seq 600); do ctl status >/dev/null 2>&1 && break; sleep 0.1; done

# Status latency in ms, one line per poll; a poll that gets no answer counts as its timeout.
(
  while kill -0 "$pid" 2>/dev/null; do
    t0=$(date +%s%N)
    "$hidactl" --socket "$work/ctl.sock" --timeout 10 status >/dev/null 2>&1 || true
    echo $((($(date +%s%N) - t0) / 1000000))
    sleep 0.5
  done
) > "$work/latency" &
poller=$!

# One connection sending a byte a second, never a newline, for 10 s.
trickle() {
  python3 - "$work/ctl.sock" <<'EOF' &
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(sys.argv[1])
try:
    for _ in range(10):
        s.send(b"s")
        time.sleep(1)
except OSError:
    pass  # dropped by the server, as it should be
EOF
}

frames=$(ls "$work/rec/depth" | sort)
injected=0 completed=0
declare -A count
for i in $(seq "$cycles"); do
  fault=none
  if [ $((RANDOM % 2)) -eq 0 ]; then
    set -- $kinds
    shift $((RANDOM % $#))
    fault=$1
  fi
  restore=""
  case $fault in
    trickle) trickle ;;
    sighup)
      printf 'guidance:\n  range_m: lots\n' > "$work/hida.yaml"
      kill -HUP "$pid"
      sleep 0.5
      good_config ;;
    diskfull)
      fallocate -l "$(df --output=avail -B1 "$work/state" | tail -1)" "$work/state/filler" 2>/dev/null ||
        dd if=/dev/zero of="$work/state/filler" bs=1M 2>/dev/null || true
      restore="rm -f $work/state/filler" ;;
    truncated)
      victim=$(echo "$frames" | sed -n "$((RANDOM % 40 + 20))p")
      cp "$work/rec/depth/$victim" "$work/victim.png"
      truncate -s 200 "$work/rec/depth/$victim"
      restore="cp $work/victim.png $work/rec/depth/$victim" ;;
  esac
  ctl say start >/dev/null || true
  if [ "$fault" = dropout ]; then
    sleep 1
    mv "$work/rec/depth" "$work/rec/depth-out"
    sleep 1
    mv "$work/rec/depth-out" "$work/rec/depth"
  fi
  [ "$fault" = none ] || { injected=$((injected + 1)); count[$fault]=$((${count[$fault]:-0} + 1)); }
  deadline=$((SECONDS + ${HIDA_SOAK_CYCLE_S:-90}))
  state=""
  while [ $SECONDS -lt $deadline ]; do
    st=$(ctl status 2>/dev/null) || st=""
    state=$(echo "$st" | sed -n 's/.*"state":"\([a-z]*\)".*/\1/p')
    [ "$state" = ready ] && echo "$st" | grep -q '"perception_busy":false' && break
    sleep 0.2
  done
  [ -n "$restore" ] && eval "$restore"
  kill -0 "$pid" 2>/dev/null || { echo "cycle $i ($fault): hidad exited"; tail -30 "$work/log"; exit 1; }
  if [ "$state" = ready ]; then
    completed=$((completed + 1))
  else
    ctl say cancel >/dev/null 2>&1 || true
  fi
  printf 'cycle %3d  fault %-9s  state %s\n' "$i" "$fault" "${state:-?}"
done

kill "$poller" 2>/dev/null || true
poller=0
worst_ms=$(sort -n "$work/latency" | tail -1)
# Reported saved, and neither pruned nor present now.
lost=0
for id in $(sed -n 's/.*scans: saved \(unsegmented \)\{0,1\}scan \([0-9]*\).*/\2/p' "$work/log"); do
  grep -q "deleted old scan $id " "$work/log" && continue
  [ -d "$work/state/scans/$id" ] || { echo "lost: scan $id"; lost=$((lost + 1)); }
done
kill -TERM "$pid"
wait "$pid" || { echo "hidad exited with an error"; tail -30 "$work/log"; exit 1; }
pid=0
echo "seed $seed; faults: $(for k in "${!count[@]}"; do printf '%s %d  ' "$k" "${count[$k]}"; done)"
# What the daemon made of them, from its log.
log_count() { grep -c "$1" "$work/log" || true; }
echo "daemon: $(log_count 'storage full') storage-full lines, $(log_count 'recording unreadable') unreadable," \
  "$(log_count 'camera: back') camera back, $(log_count 'reload failed') reloads refused," \
  "$(log_count 'no complete request') clients dropped"
ok() { [ "$1" -eq 1 ] && echo ok || echo short; }
printf 'goal fault_soak_cycles: %d (target >= %d) %s\n' "$completed" "$((cycles * 9 / 10))" \
  "$(ok $((completed >= cycles * 9 / 10)))"
printf 'goal fault_soak_faults_injected: %d (target >= %d) %s\n' "$injected" "$((cycles / 4))" \
  "$(ok $((injected >= cycles / 4)))"
printf 'goal fault_soak_status_worst: %.1f s (target <= 5) %s\n' "$(echo "$worst_ms / 1000" | bc -l)" \
  "$(ok $((worst_ms <= 5000)))"
printf 'goal fault_soak_scans_lost: %d (target <= 0) %s\n' "$lost" "$(ok $((lost == 0)))"
