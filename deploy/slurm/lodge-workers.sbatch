#!/usr/bin/env bash
# lodge-workers.sbatch: workers as a Slurm job array, for a long-lived coordinator (systemd,
# deploy/systemd/, or a container) that outlives any one allocation. Each array task is one
# lodge-worker on one node; grow the pool with another array, shrink it with scancel (the
# worker gets SIGTERM, hands its segments back and they are requeued at once).
#
#   export LODGE_MODEL=/shared/models/lodge.safetensors
#   export LODGE_COORDINATOR_WORKERS=tcp://coordinator.example:5555
#   sbatch --array=1-8 --cpus-per-task=16 deploy/slurm/lodge-workers.sbatch   # grow by 8
#   scancel JOBID_[5-8]                                                        # shrink by 4
#
# Environment: LODGE_MODEL, LODGE_COORDINATOR_WORKERS (required); LODGE_BIN, LODGE_THREADS
# (threads per segment, default 1), LODGE_WORKER_ARGS (e.g. CURVE keys: "--server-key
# /shared/keys/coordinator.pub --key /shared/keys/worker.key").
# --signal=B:TERM@120 sends SIGTERM two minutes before the time limit, so a worker whose
# allocation ends hands its segments back instead of losing them to the deadline.
#SBATCH --job-name=lodge-worker
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --time=12:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=lodge-worker-%A_%a.log
set -euo pipefail
: "${LODGE_MODEL:?set LODGE_MODEL to the bundle (.safetensors)}"
: "${LODGE_COORDINATOR_WORKERS:?set LODGE_COORDINATOR_WORKERS to tcp://coordinator:5555}"
bin=${LODGE_BIN:+$LODGE_BIN/}
threads=${LODGE_THREADS:-1}
cpus=${SLURM_CPUS_PER_TASK:-${SLURM_CPUS_ON_NODE:-1}}
capacity=$(( cpus / threads )); [ "$capacity" -ge 1 ] || capacity=1
# shellcheck disable=SC2086  # LODGE_WORKER_ARGS is a list of flags
exec "${bin}lodge-worker" --connect "$LODGE_COORDINATOR_WORKERS" --model "$LODGE_MODEL" \
  --capacity "$capacity" --threads "$threads" \
  --name "${SLURMD_NODENAME:-$(hostname)}-${SLURM_ARRAY_JOB_ID:-0}_${SLURM_ARRAY_TASK_ID:-0}" \
  ${LODGE_WORKER_ARGS:-}
