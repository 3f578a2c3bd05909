#!/usr/bin/env bash
# lodge-batch.sbatch: one Slurm job generates the dances of a directory of songs on its whole
# allocation. The coordinator runs here (the batch step, on the allocation's first node), one
# lodge-worker is srun'd on every node (capacity = the task's CPUs / LODGE_THREADS), the songs
# are submitted as one batch, waited for, fetched into OUT_DIR, and everything is shut down.
#
#   LODGE_MODEL=/shared/models/lodge.safetensors \
#     sbatch --nodes=4 --cpus-per-task=16 deploy/slurm/lodge-batch.sbatch /shared/songs /shared/out
#
# Writes OUT_DIR/<song>.npy + <song>.json per song (as `lodge generate`); exits non-zero if a job
# failed. Environment (all optional except LODGE_MODEL):
#   LODGE_MODEL        the bundle, on storage every node reads (deploy/slurm/README.md)
#   LODGE_BIN          folder of lodge, lodge-coordinator, lodge-worker (default: from PATH)
#   LODGE_THREADS      compute threads per segment (default 1: capacity = CPUs per task)
#   LODGE_SUBMIT_ARGS  extra `lodge submit` flags, e.g. "--seed 7 --genre 3 --steps 25"
#   LODGE_STATE_DIR    the coordinator's job store and scratch (default: node-local /tmp)
#   LODGE_COORDINATOR_HOST  the address workers reach this node at (default: hostname)
#   LODGE_WORKERS_PORT, LODGE_CLIENTS_PORT  fixed ports (default: any free port)
#SBATCH --job-name=lodge-batch
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --time=04:00:00
#SBATCH --output=lodge-batch-%j.log
set -euo pipefail

songs=${1:?usage: sbatch lodge-batch.sbatch SONGS_DIR OUT_DIR}
out=${2:?usage: sbatch lodge-batch.sbatch SONGS_DIR OUT_DIR}
: "${LODGE_MODEL:?set LODGE_MODEL to the bundle (.safetensors) every node can read}"
bin=${LODGE_BIN:+$LODGE_BIN/}
threads=${LODGE_THREADS:-1}
host=${LODGE_COORDINATOR_HOST:-$(hostname)}
state=${LODGE_STATE_DIR:-${TMPDIR:-/tmp}/lodge-${SLURM_JOB_ID:-$$}}
mkdir -p "$state" "$out"

log() { echo "lodge-batch: $*"; }

# 1. The coordinator, here; its first stdout line carries the resolved ports.
"${bin}lodge-coordinator" --model "$LODGE_MODEL" --store "$state/jobs.db" \
  --output-dir "$state/output" \
  --workers-bind "tcp://*:${LODGE_WORKERS_PORT:-*}" \
  --clients-bind "tcp://*:${LODGE_CLIENTS_PORT:-*}" >"$state/coordinator.out" &
coordinator=$!
workers=
cleanup() {
  # Workers first (SIGTERM to the tasks of step 0, the worker srun: they hand their segments
  # back and exit; a SIGTERM to srun itself would make Slurm kill the step), then the
  # coordinator.
  if [ -n "$workers" ]; then
    scancel --signal=TERM "${SLURM_JOB_ID}.0" 2>/dev/null ||
      kill -TERM "$workers" 2>/dev/null || true
    wait "$workers" || true
  fi
  kill -TERM "$coordinator" 2>/dev/null || true
  wait "$coordinator" || true
  log "shut down"
}
trap cleanup EXIT
for _ in $(seq 600); do
  grep -q '^LISTENING' "$state/coordinator.out" 2>/dev/null && break
  kill -0 "$coordinator" 2>/dev/null || { log "coordinator exited"; exit 1; }
  sleep 0.1
done
line=$(grep '^LISTENING' "$state/coordinator.out") || { log "coordinator did not start"; exit 1; }
wport=${line#*workers=tcp://*:}; wport=${wport%% *}
cport=${line##*clients=tcp://*:}
export LODGE_COORDINATOR="tcp://$host:$cport"
log "coordinator on $host: workers port $wport, clients port $cport"

# 2. One worker per node, sized from the allocation: this job's first step (step 0).
export LODGE_MODEL LODGE_THREADS="$threads" LODGE_WORKERS_AT="tcp://$host:$wport"
export LODGE_BIN_PREFIX="$bin"
srun --ntasks-per-node=1 --kill-on-bad-exit=0 bash -c '
  cpus=${SLURM_CPUS_PER_TASK:-${SLURM_CPUS_ON_NODE:-1}}
  capacity=$(( cpus / LODGE_THREADS )); [ "$capacity" -ge 1 ] || capacity=1
  exec "${LODGE_BIN_PREFIX}lodge-worker" --connect "$LODGE_WORKERS_AT" --model "$LODGE_MODEL" \
    --capacity "$capacity" --threads "$LODGE_THREADS" \
    --name "${SLURMD_NODENAME:-$(hostname)}-$SLURM_PROCID"' &
workers=$!

# 3. The batch: one job per song; wait for each; fetch its motion into OUT_DIR.
# shellcheck disable=SC2086  # LODGE_SUBMIT_ARGS is a list of flags
mapfile -t jobs < <("${bin}lodge" submit "$songs" ${LODGE_SUBMIT_ARGS:-})
log "submitted ${#jobs[@]} job(s): ${jobs[*]}"
failed=0
for job in "${jobs[@]}"; do
  if "${bin}lodge" wait "$job"; then
    "${bin}lodge" get "$job" -o "$out"
  else
    failed=$((failed + 1))
    "${bin}lodge" status "$job" || true
  fi
done
"${bin}lodge" workers
"${bin}lodge" list
log "$(( ${#jobs[@]} - failed )) of ${#jobs[@]} job(s) succeeded; outputs in $out;" \
  "store $state/jobs.db"
[ "$failed" -eq 0 ]
