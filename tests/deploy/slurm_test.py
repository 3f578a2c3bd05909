#!/usr/bin/env python3
"""A real Slurm cluster on localhost runs deploy/slurm/lodge-batch.sbatch (CTest label slurm).

Brings up munged, slurmctld and two slurmd ("nodes" n1 and n2 on this host, each on its own
port, 1 CPU each) from a generated slurm.conf in a temporary folder, makes a tiny random bundle
and two short songs, submits OUR sbatch script over both nodes, waits for it, and checks:
  - the job store shows the segments of one job done by at least two srun'd workers;
  - every output equals `lodge generate`'s byte for byte (same song, model and seed).
Everything is torn down at the end, whatever happened. Exits 77 (CTest SKIP_RETURN_CODE) with
the reason when the machine cannot run it (not root, Slurm/munge missing, slurmd not coming
up); it never passes without running the job.

Waiting on daemons uses polling with deadlines (external processes offer no event to wait on).
Ports: the free ports the kernel hands out for port 0, closed just before the daemons bind them.
"""
import argparse
import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import tempfile
import time

from deploy_test_util import (add_binary_args, free_ports, fresh_work_dir, make_song, skip,
                              tiny_model, wait_for)

DAEMON_DEADLINE_S = 60     # munged/slurmctld/slurmd up, nodes idle
JOB_DEADLINE_S = 240       # the sbatch job (tiny model: seconds on 2 cores)
SONG_SECONDS = (10, 18)    # >= 8.5 s (improved mode's minimum); 2 and 3 local windows
SEED = 5


def log(msg):
    print(f"slurm_test: {msg}", flush=True)


def run(cmd, **kw):
    log("$ " + " ".join(str(c) for c in cmd))
    return subprocess.run([str(c) for c in cmd], check=True, **kw)


SLURM_CONF = """\
ClusterName=lodgetest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={dir}/munge.sock
CredType=cred/munge
StateSaveLocation={dir}/state
SlurmdSpoolDir={dir}/spool-%n
SlurmctldPidFile={dir}/slurmctld.pid
SlurmdPidFile={dir}/slurmd-%n.pid
SlurmctldLogFile={dir}/slurmctld.log
SlurmdLogFile={dir}/slurmd-%n.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
ReturnToService=2
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
PlugStackConfig=/dev/null
InactiveLimit=0
KillWait=5
NodeName=n1 NodeHostname={host} NodeAddr=127.0.0.1 Port={port1} CPUs=1 RealMemory=500 State=UNKNOWN
NodeName=n2 NodeHostname={host} NodeAddr=127.0.0.1 Port={port2} CPUs=1 RealMemory=500 State=UNKNOWN
PartitionName=lodge Nodes=n1,n2 Default=YES MaxTime=INFINITE State=UP
"""


class Cluster:
    """munged + slurmctld + 2 slurmd in `d`; stop() tears all of them down."""

    def __init__(self, d):
        self.d = d
        self.conf = os.path.join(d, "slurm.conf")
        self.env = dict(os.environ, SLURM_CONF=self.conf)
        self.started = []

    def pid(self, name):
        try:
            with open(os.path.join(self.d, name)) as f:
                return int(f.read().strip())
        except (OSError, ValueError):
            return None

    def start(self):
        d = self.d
        os.makedirs(os.path.join(d, "state"))
        key = os.path.join(d, "munge.key")
        run(["mungekey", "--create", f"--keyfile={key}"])
        os.chmod(d, 0o755)  # munged wants its socket's folder reachable
        run(["munged", "--force", f"--socket={d}/munge.sock", f"--key-file={key}",
             f"--log-file={d}/munged.log", f"--pid-file={d}/munged.pid",
             f"--seed-file={d}/munged.seed"])
        self.started.append("munged.pid")
        ctld, p1, p2 = free_ports(3)
        with open(self.conf, "w") as f:
            f.write(SLURM_CONF.format(host=socket.gethostname(), ctld_port=ctld, port1=p1,
                                      port2=p2, dir=d))
        run(["slurmctld", "-f", self.conf, "-i"], env=self.env)
        self.started.append("slurmctld.pid")
        for node in ("n1", "n2"):
            r = subprocess.run(["slurmd", "-f", self.conf, "-N", node], env=self.env,
                               capture_output=True, text=True)
            if r.returncode != 0:
                skip(f"slurmd -N {node} cannot run here: {r.stderr.strip()} {self.tail(node)}")
            self.started.append(f"slurmd-{node}.pid")

        def idle():
            r = subprocess.run(["sinfo", "-h", "-N", "-o", "%N %t"], env=self.env,
                               capture_output=True, text=True)
            states = dict(line.split() for line in r.stdout.splitlines() if line.strip())
            return states.get("n1") == "idle" and states.get("n2") == "idle"

        if not wait_for("nodes n1, n2 idle", idle, DAEMON_DEADLINE_S, log):
            skip("the slurmd nodes never became idle: " + self.tail("n1"))
        log("Slurm up: 2 nodes idle")

    def tail(self, node):
        try:
            with open(os.path.join(self.d, f"slurmd-{node}.log")) as f:
                return "slurmd log: " + " | ".join(f.read().splitlines()[-5:])
        except OSError:
            return "(no slurmd log)"

    def stop(self):
        if "slurmctld.pid" in self.started:
            subprocess.run(["scontrol", "shutdown"], env=self.env, capture_output=True)
        for name in reversed(self.started):
            pid = self.pid(name)
            if pid is None:
                continue
            if name == "munged.pid":
                subprocess.run(["munged", "--stop", f"--socket={self.d}/munge.sock"],
                               capture_output=True)
            try:
                if not wait_for(f"{name} ({pid}) to exit", lambda: not alive(pid), 15, log):
                    os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(self.d, ignore_errors=True)
        log("Slurm torn down")


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie (already exited, not yet reaped by init) counts as gone.
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def main():
    ap = argparse.ArgumentParser()
    add_binary_args(ap)
    ap.add_argument("--sbatch-script", required=True)
    a = ap.parse_args()

    if os.geteuid() != 0:
        skip("needs root (slurmd runs job steps as their user; .ci/run runs as root)")
    missing = [b for b in ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "sinfo",
                           "scontrol") if shutil.which(b) is None]
    if missing:
        skip("missing " + ", ".join(missing) +
             " (deploy/install-deps.sh --deploy-tests installs slurm-wlm, munge)")

    bin_dir = fresh_work_dir(a)
    work = a.work_dir
    songs, out, ref, state = (os.path.join(work, x) for x in ("songs", "out", "ref", "state"))
    for p in (songs, out, ref):
        os.makedirs(p)
    lodge = a.lodge
    model = tiny_model(lodge, os.path.join(work, "tiny.safetensors"))
    for i, secs in enumerate(SONG_SECONDS):
        make_song(os.path.join(songs, f"song{i}.wav"), secs, 220 + 110 * i)

    cluster = Cluster(tempfile.mkdtemp(prefix="lodge-slurm-"))
    try:
        cluster.start()
        job_log = os.path.join(work, "lodge-batch.log")
        env = dict(cluster.env, LODGE_MODEL=model, LODGE_BIN=bin_dir, LODGE_STATE_DIR=state,
                   LODGE_SUBMIT_ARGS=f"--seed {SEED}")
        try:
            socket.gethostbyname(socket.gethostname())
        except OSError:  # the script's default (the batch node's hostname) would not resolve
            log(f"hostname {socket.gethostname()} does not resolve: workers use 127.0.0.1")
            env["LODGE_COORDINATOR_HOST"] = "127.0.0.1"
        t0 = time.monotonic()
        r = subprocess.run(["sbatch", "--wait", "--nodes=2", "--ntasks-per-node=1",
                            "--cpus-per-task=1", f"--output={job_log}", a.sbatch_script, songs,
                            out], env=env, timeout=JOB_DEADLINE_S)
        log(f"sbatch --wait exited {r.returncode} after {time.monotonic() - t0:.1f} s; job log:")
        with open(job_log) as f:
            sys.stdout.write(f.read())
        if r.returncode != 0:
            log("FAILED: the sbatch job failed")
            return 1
    finally:
        cluster.stop()

    # Which srun'd worker did which segment (the coordinator's job store).
    db = sqlite3.connect(os.path.join(state, "jobs.db"))
    rows = db.execute("SELECT job_id, worker, COUNT(*) FROM attempts WHERE outcome = 'ok' "
                      "GROUP BY job_id, worker ORDER BY job_id, worker").fetchall()
    log("segments done per job and worker (job store attempts table):")
    per_job = {}
    for job, worker, n in rows:
        log(f"  job {job}: worker {worker}: {n} segment(s)")
        per_job.setdefault(job, set()).add(worker)
    spread = [j for j, ws in per_job.items() if len(ws) >= 2]
    if len(per_job) != len(SONG_SECONDS) or not spread:
        log(f"FAILED: want {len(SONG_SECONDS)} jobs, one of them over >= 2 workers; got {per_job}")
        return 1
    log(f"job {spread[0]}'s segments were spread over workers {sorted(per_job[spread[0]])}")

    failures = 0
    for i in range(len(SONG_SECONDS)):
        song = os.path.join(songs, f"song{i}.wav")
        run([lodge, "generate", song, "-m", model, "--seed", SEED, "-o", ref])
        with open(os.path.join(out, f"song{i}.npy"), "rb") as f:
            got = f.read()
        with open(os.path.join(ref, f"song{i}.npy"), "rb") as f:
            want = f.read()
        same = got == want
        log(f"song{i}.npy: Slurm {len(got)} bytes, lodge generate {len(want)} bytes: "
            f"{'byte-identical' if same else 'DIFFERENT'}")
        failures += not same
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
