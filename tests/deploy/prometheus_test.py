#!/usr/bin/env python3
"""Debian's real `prometheus` scrapes a real lodge-coordinator's /metrics during a job.

A coordinator (--metrics-bind 127.0.0.1:0, tiny random bundle) gets a job before any worker
exists, so its segments stay queued; Prometheus (generated scrape config, 1 s interval) must
then report lodge_segments_queued > 0 through its HTTP API. A worker is started, the job
finishes, and the API must report lodge_segments_queued == 0 and the segment latency
histogram's count equal to the job's windows. Exits 77 (CTest SKIP_RETURN_CODE) with the reason
when the prometheus binary is missing.

Waiting on Prometheus uses polling of its API with deadlines (it offers nothing to wait on).
Prometheus's own port is a free port the kernel handed out for port 0, closed just before.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.parse
import urllib.request

from deploy_test_util import (add_binary_args, free_ports, fresh_work_dir, make_song, skip,
                              tiny_model)

DEADLINE_S = 60
SCRAPE_INTERVAL = "1s"
SONG_SECONDS = 10  # 2 local windows


def log(msg):
    print(f"prometheus_test: {msg}", flush=True)


def read_line(proc, prefix, deadline_s):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith(prefix):
            return line.strip()
    raise RuntimeError(f"no '{prefix}' line from the coordinator")


def query(api, promql):
    url = f"{api}/api/v1/query?" + urllib.parse.urlencode({"query": promql})
    with urllib.request.urlopen(url, timeout=5) as r:
        body = json.load(r)
    if body.get("status") != "success":
        raise RuntimeError(f"{url}: {body}")
    return body["data"]["result"]


def wait_query(api, promql, pred, what):
    end = time.monotonic() + DEADLINE_S
    last = None
    while time.monotonic() < end:
        try:
            last = query(api, promql)
            if pred(last):
                log(f"{promql} -> {json.dumps(last)}")
                return last
        except OSError:
            pass  # Prometheus not listening yet
        time.sleep(0.25)
    raise RuntimeError(f"timed out waiting for {what}: {promql} last returned {last}")


def value(result):
    return float(result[0]["value"][1]) if result else None


def main():
    ap = argparse.ArgumentParser()
    add_binary_args(ap)
    a = ap.parse_args()
    prom = shutil.which("prometheus")
    if prom is None:
        skip("no prometheus binary (Debian package prometheus, deploy/install-deps.sh)")
    fresh_work_dir(a)
    work = a.work_dir
    lodge = a.lodge
    model = tiny_model(lodge, os.path.join(work, "tiny.safetensors"))
    song = make_song(os.path.join(work, "song.wav"), SONG_SECONDS, 220)
    procs = []
    try:
        coord = subprocess.Popen(
            [a.coordinator, "--model", model,
             "--store", os.path.join(work, "jobs.db"), "--output-dir", os.path.join(work, "out"),
             "--workers-bind", "tcp://127.0.0.1:*", "--clients-bind", "tcp://127.0.0.1:*",
             "--metrics-bind", "127.0.0.1:0"],
            stdout=subprocess.PIPE, stderr=open(os.path.join(work, "coordinator.log"), "w"),
            text=True)
        procs.append(coord)
        listening = read_line(coord, "LISTENING", DEADLINE_S)
        metrics_url = read_line(coord, "METRICS", DEADLINE_S).split()[1]
        workers_ep = listening.split("workers=")[1].split()[0]
        clients_ep = listening.split("clients=")[1].split()[0]
        target = metrics_url.split("//")[1].split("/")[0]
        log(f"coordinator: {listening}; metrics at {metrics_url}")

        # The job first: with no worker its segments stay queued while Prometheus scrapes.
        env = dict(os.environ, LODGE_COORDINATOR=clients_ep)
        job = subprocess.run([lodge, "submit", song], env=env, check=True, capture_output=True,
                             text=True).stdout.strip()
        log(f"submitted job {job}")

        port, = free_ports(1)
        config = os.path.join(work, "prometheus.yml")
        with open(config, "w") as f:
            f.write(f"global:\n  scrape_interval: {SCRAPE_INTERVAL}\n"
                    f"scrape_configs:\n  - job_name: lodge-coordinator\n"
                    f"    static_configs:\n      - targets: ['{target}']\n")
        procs.append(subprocess.Popen(
            [prom, f"--config.file={config}", f"--storage.tsdb.path={work}/tsdb",
             f"--web.listen-address=127.0.0.1:{port}"],
            stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "prometheus.log"), "w")))
        api = f"http://127.0.0.1:{port}"
        queued = wait_query(api, 'lodge_segments_queued{job="lodge-coordinator"}',
                            lambda r: r and value(r) > 0, "queued segments > 0")
        wait_query(api, "up", lambda r: r and value(r) == 1, "the target up")

        procs.append(subprocess.Popen(
            [a.worker, "--connect", workers_ep, "--model", model,
             "--name", "prom-worker"],
            stderr=open(os.path.join(work, "worker.log"), "w")))
        subprocess.run([lodge, "wait", job], env=env, check=True)
        log(f"job {job} succeeded")
        wait_query(api, "lodge_segments_queued", lambda r: r and value(r) == 0,
                   "queued segments back to 0")
        windows = value(queued)
        wait_query(api, "lodge_segment_latency_seconds_count",
                   lambda r: r and value(r) == windows, f"{windows:g} segments timed")
        wait_query(api, 'lodge_jobs{state="succeeded"}', lambda r: r and value(r) == 1,
                   "one succeeded job")
        wait_query(api, 'lodge_worker_segments_done{worker="prom-worker"}',
                   lambda r: r and value(r) == windows, "the worker's segments")
        wait_query(api, "lodge_global_stage_seconds_count", lambda r: r and value(r) == 1,
                   "one global stage timed")
        wait_query(api, "lodge_store_bytes", lambda r: r and value(r) > 0, "the store's size")
        log("PASSED: Prometheus scraped the coordinator and its API returned the series")
        return 0
    except (RuntimeError, subprocess.CalledProcessError) as e:
        log(f"FAILED: {e}")
        for name in ("coordinator.log", "worker.log", "prometheus.log"):
            p = os.path.join(work, name)
            if os.path.exists(p):
                with open(p) as f:
                    log(f"--- {name} (tail)\n" + "".join(f.readlines()[-20:]))
        return 1
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


if __name__ == "__main__":
    sys.exit(main())
