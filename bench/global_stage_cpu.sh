#!/usr/bin/env bash
# The coordinator's CPU time per song against the song's total compute (issue 16, "Real"):
# lodge-coordinator --global-stage PLACEMENT (default workers) with a full-size random bundle,
# WORKERS lodge-workers (default 2, --threads 1, capacity 1) on this machine, one song of FRAMES
# feature frames (default 1024, ~34 s at 30 fps). CPU = utime + stime from /proc/PID/stat,
# counted from just before the submit to the job's end (model loading excluded), so it is
# meaningful on a loaded machine where wall time is not. Not a test: run by hand.
#
#   bench/global_stage_cpu.sh [PLACEMENT] [WORKERS] [FRAMES]     (BUILD=build by default)
set -euo pipefail
placement=${1:-workers}
nworkers=${2:-2}
frames=${3:-1024}
build=${BUILD:-build}
work=$(mktemp -d /tmp/lodge-global-cpu.XXXXXX)
bundle=${BUNDLE:-/tmp/full.safetensors}
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

[ -f "$bundle" ] || "$build/cli/lodge" convert --random --preset full -o "$bundle" >/dev/null
# (frames, 35) float32 .npy of smooth pseudo-features (no numpy needed).
python3 - "$work/song.npy" "$frames" <<'PY'
import math, struct, sys
path, t = sys.argv[1], int(sys.argv[2])
header = "{'descr': '<f4', 'fortran_order': False, 'shape': (%d, 35), }" % t
header += " " * (63 - (10 + len(header)) % 64) + "\n"
with open(path, "wb") as f:
    f.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode())
    f.write(struct.pack("<%df" % (t * 35), *[math.sin(0.1 * i) for i in range(t * 35)]))
PY

ticks=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' "/proc/$1/stat"; }  # utime + stime, clock ticks

"$build/coordinator/lodge-coordinator" --model "$bundle" --workers-bind tcp://127.0.0.1:* \
  --clients-bind tcp://127.0.0.1:* --store "$work/jobs.db" --output-dir "$work/out" \
  --global-stage "$placement" --log-level warn > "$work/coordinator.out" 2> "$work/coordinator.log" &
cpid=$!
pids+=("$cpid")
until grep -q '^LISTENING' "$work/coordinator.out"; do
  kill -0 "$cpid" 2>/dev/null || { cat "$work/coordinator.log"; exit 1; }
  sleep 0.2
done
line=$(grep '^LISTENING' "$work/coordinator.out")
wep=${line#*workers=}; wep=${wep%% *}
cep=${line#*clients=}
wpids=()
for i in $(seq 1 "$nworkers"); do
  "$build/worker/lodge-worker" --connect "$wep" --model "$bundle" --threads 1 --capacity 1 \
    --name "w$i" --log-level warn 2> "$work/worker$i.log" &
  wpids+=($!)
  pids+=($!)
done
# Every worker has loaded the model and said READY before the clock starts.
until [ "$("$build/cli/lodge" workers --coordinator "$cep" --json | grep -o '"name"' | wc -l)" -ge "$nworkers" ]; do
  sleep 0.5
done
# The coordinator's idle cost (heartbeats, its poll loop, ZeroMQ's I/O thread), which grows with
# wall time, not with compute: IDLE_S seconds with the workers connected and no job.
idle_s=${IDLE_S:-30}
i0=$(cpu "$cpid")
sleep "$idle_s"
i1=$(cpu "$cpid")
c0=$(cpu "$cpid")
w0=0; for p in "${wpids[@]}"; do w0=$((w0 + $(cpu "$p"))); done
t0=$(date +%s.%N)
job=$("$build/cli/lodge" submit "$work/song.npy" --coordinator "$cep" --seed 1 | head -1)
"$build/cli/lodge" wait "$job" --coordinator "$cep" > /dev/null
t1=$(date +%s.%N)
c1=$(cpu "$cpid")
w1=0; for p in "${wpids[@]}"; do w1=$((w1 + $(cpu "$p"))); done

awk -v c=$((c1 - c0)) -v w=$((w1 - w0)) -v hz="$ticks" -v t0="$t0" -v t1="$t1" \
    -v idle=$((i1 - i0)) -v idle_s="$idle_s" -v pl="$placement" -v n="$nworkers" -v f="$frames" 'BEGIN {
  total = c + w
  wall = t1 - t0
  share = (total > 0) ? 100 * c / total : 0
  rate = idle / hz / idle_s
  fixed = c / hz - rate * wall
  printf "global-stage=%s workers=%d frames=%d wall=%.1f s\n", pl, n, f, wall
  printf "coordinator CPU %.2f s, workers CPU %.2f s, total %.2f s\n", c / hz, w / hz, total / hz
  printf "coordinator share of the song compute: %.3f %%\n", share
  printf "coordinator idle cost %.2f ms/s (%d s measured); per-song work beyond it %.2f s = %.3f %%\n",
         1000 * rate, idle_s, fixed, (total > 0) ? 100 * fixed * hz / total : 0
}'
# Per coordinator thread (ZeroMQ names its own; the others are the server and pool threads).
for t in /proc/"$cpid"/task/*; do
  printf "  thread %-16s %6.2f s since start\n" "$(cat "$t/comm")" "$(awk -v hz="$ticks" '{print ($14 + $15) / hz}' "$t/stat")"
done
