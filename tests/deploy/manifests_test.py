#!/usr/bin/env python3
"""Checks deploy/k8s, deploy/container (compose file, Dockerfile) against the real binaries.

Every manifest is parsed (PyYAML). Checked:
  - every `--flag` a container passes exists in that binary's `--help` (coordinator, worker,
    lodge), and each daemon gets its required flags;
  - bind ports in the flags equal the named container ports; Services select the pods' labels
    and target named ports that exist; the worker's --connect names a Service and port that
    reach the coordinator's worker port; the StatefulSet's serviceName is a headless Service;
  - probes use named ports that exist, and HTTP probes paths the coordinator really serves
    (asked of a running coordinator with --metrics-bind);
  - key files in the flags lie under a mounted Secret volume whose items come from keys the
    kustomization's secretGenerator provides; every kustomization resource exists;
  - the HPA and the KEDA ScaledObject scale the worker Deployment on a metric the running
    coordinator really exports;
  - compose: the same flag checks, the worker connects to the coordinator service's worker
    port, the model and output volumes are mounted, the build uses the Dockerfile;
  - Dockerfile: the build stage runs deploy/install-deps.sh (the script .ci/run runs), the
    runtime stage runs as a non-root USER, the entrypoint dispatches both daemons;
  - the Slurm scripts and systemd units (deploy/slurm, deploy/systemd): every `--flag` given to
    lodge-coordinator / lodge-worker, and in the LODGE_COORDINATOR_ARGS / LODGE_WORKER_ARGS
    examples of their comments and READMEs, exists in that binary's `--help` (so no script keeps
    a removed or deprecated spelling such as --heartbeat-ms: deprecated flags are hidden).
Exits 77 (SKIPPED) without PyYAML.
"""
import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import urllib.request

from deploy_test_util import add_binary_args, fresh_work_dir, skip, tiny_model

try:
    import yaml
except ImportError:
    skip("no PyYAML (Debian python3-yaml, deploy/install-deps.sh)")

FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")
KEY_FLAGS = {"--curve-key", "--allow-workers", "--allow-clients", "--server-key", "--key"}
REQUIRED = {"coordinator": {"--model"}, "worker": {"--model", "--connect"}}

errors = []


def check(cond, msg):
    if not cond:
        errors.append(msg)
    return cond


def help_flags(binary, *sub):
    r = subprocess.run([binary, *sub, "--help"], capture_output=True, text=True)
    flags = set(FLAG.findall(r.stdout))
    if not flags:
        raise SystemExit(f"{binary} {' '.join(sub)} --help printed no flags: {r.stderr}")
    return flags


def arg_map(args):
    """{'--flag': value} from ['--flag', 'value', ...] (a flag followed by a flag maps to '')."""
    out = {}
    for i, a in enumerate(args):
        if a.startswith("--"):
            nxt = args[i + 1] if i + 1 < len(args) else ""
            out[a] = "" if nxt.startswith("--") else nxt
    return out


def on_mount(path, mounts):
    return any(path == mp.rstrip("/") or path.startswith(mp.rstrip("/") + "/") for mp in mounts)


def bind_port(value):
    m = re.search(r":(\d+)$", value)
    return int(m.group(1)) if m else None


def check_daemon_args(where, args, flags):
    """args = [daemon, --flag, value, ...] as given to lodge-entrypoint."""
    if not check(args and args[0] in flags, f"{where}: args must start with coordinator|worker, "
                 f"got {args[:1]}"):
        return None, {}
    daemon = args[0]
    amap = arg_map(args[1:])
    for f in amap:
        check(f in flags[daemon], f"{where}: {daemon} has no flag {f} (see lodge-{daemon} --help)")
    for f in REQUIRED[daemon]:
        check(f in amap, f"{where}: {daemon} needs {f}")
    return daemon, amap


def load_all(path):
    with open(path) as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def served_paths_and_metrics(args, work):
    """Starts the coordinator with --metrics-bind; returns (paths that answer 200, metric names)."""
    model = tiny_model(args.lodge, os.path.join(work, "tiny.safetensors"))
    p = subprocess.Popen([args.coordinator, "--model", model, "--store", ":memory:",
                          "--output-dir", os.path.join(work, "out"),
                          "--workers-bind", "tcp://127.0.0.1:*",
                          "--clients-bind", "tcp://127.0.0.1:*", "--metrics-bind", "127.0.0.1:0"],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        url = None
        for line in p.stdout:
            if line.startswith("METRICS "):
                url = line.split()[1]
                break
        if url is None:
            raise SystemExit("the coordinator printed no METRICS line")
        base = url.rsplit("/", 1)[0]
        ok = set()
        text = ""
        for path in ("/metrics", "/healthz"):
            with urllib.request.urlopen(base + path, timeout=5) as r:
                if r.status == 200:
                    ok.add(path)
                    if path == "/metrics":
                        text = r.read().decode()
        names = set(re.findall(r"^# TYPE (\S+) ", text, re.M))
        return ok, names
    finally:
        p.terminate()
        p.wait(timeout=15)


def check_k8s(src, flags, served, metric_names):
    k8s = os.path.join(src, "deploy", "k8s")
    docs = []
    for path in sorted(glob.glob(os.path.join(k8s, "**", "*.yaml"), recursive=True)):
        for d in load_all(path):
            check("kind" in d and "metadata" in d or d.get("kind") == "Kustomization",
                  f"{path}: a document without kind/metadata")
            docs.append((os.path.relpath(path, k8s), d))
    by_kind = {}
    for rel, d in docs:
        by_kind.setdefault(d["kind"], []).append((rel, d))
    # kustomization: resources exist; the Secret's keys.
    (krel, kust), = by_kind["Kustomization"]
    for res in kust["resources"]:
        check(os.path.exists(os.path.join(k8s, res)), f"{krel}: resource {res} does not exist")
    secrets = {g["name"]: {os.path.basename(f) for f in g["files"]}
               for g in kust.get("secretGenerator", [])}
    for rel, d in by_kind.get("Secret", []):
        secrets[d["metadata"]["name"]] = set(d.get("data", {})) | set(d.get("stringData", {}))
    services = {d["metadata"]["name"]: d for _, d in by_kind.get("Service", [])}
    workloads = by_kind.get("StatefulSet", []) + by_kind.get("Deployment", [])
    check(len(by_kind.get("StatefulSet", [])) == 1, "want one StatefulSet (the coordinator)")
    daemons = {}
    for rel, w in workloads:
        name = w["metadata"]["name"]
        where = f"{rel} {w['kind']} {name}"
        spec = w["spec"]
        tmpl = spec["template"]
        labels = tmpl["metadata"]["labels"]
        sel = spec["selector"]["matchLabels"]
        check(all(labels.get(k) == v for k, v in sel.items()),
              f"{where}: selector {sel} does not match the pod labels {labels}")
        pod = tmpl["spec"]
        volumes = {v["name"]: v for v in pod.get("volumes", [])}
        claims = {c["metadata"]["name"] for c in spec.get("volumeClaimTemplates", [])}
        for c in pod["containers"]:
            cw = f"{where} container {c['name']}"
            daemon, amap = check_daemon_args(cw, c.get("args", []), flags)
            if daemon is None:
                continue
            daemons[daemon] = (w, c, amap, labels)
            ports = {p["name"]: p["containerPort"] for p in c.get("ports", [])}
            for flag, pname in (("--workers-bind", "workers"), ("--clients-bind", "clients"),
                                ("--metrics-bind", "metrics")):
                if flag in amap:
                    check(ports.get(pname) == bind_port(amap[flag]),
                          f"{cw}: {flag} {amap[flag]} but containerPort {pname} = "
                          f"{ports.get(pname)}")
            for probe_name in ("livenessProbe", "readinessProbe", "startupProbe"):
                probe = c.get(probe_name)
                if probe is None:
                    continue
                action = probe.get("httpGet") or probe.get("tcpSocket")
                check(action is not None, f"{cw}: {probe_name} is neither httpGet nor tcpSocket")
                if action is None:
                    continue
                port = action["port"]
                check(port in ports or port in ports.values(),
                      f"{cw}: {probe_name} port {port} is not a container port {ports}")
                if "httpGet" in probe:
                    check(ports.get(port) == bind_port(amap.get("--metrics-bind", "")),
                          f"{cw}: {probe_name} HTTP port {port} is not --metrics-bind's")
                    check(probe["httpGet"]["path"] in served,
                          f"{cw}: {probe_name} path {probe['httpGet']['path']} is not served "
                          f"(served: {sorted(served)})")
            mounts = {m["mountPath"]: m["name"] for m in c.get("volumeMounts", [])}
            for m in c.get("volumeMounts", []):
                check(m["name"] in volumes or m["name"] in claims,
                      f"{cw}: volumeMount {m['name']} has no volume")
            for flag in ("--model", "--store", "--output-dir"):
                if flag in amap and amap[flag] != ":memory:":
                    check(on_mount(amap[flag], mounts),
                          f"{cw}: {flag} {amap[flag]} is on no mounted volume")
            for flag in KEY_FLAGS & set(amap):
                path = amap[flag]
                mp = os.path.dirname(path)
                vol = volumes.get(mounts.get(mp, ""), {})
                sec = vol.get("secret")
                if not check(sec is not None, f"{cw}: {flag} {path} is not in a Secret volume"):
                    continue
                items = {i["path"]: i["key"] for i in sec.get("items", [])}
                fname = os.path.basename(path)
                key = items.get(fname, None if items else fname)
                check(key is not None, f"{cw}: {flag} {path}: no item of Secret "
                      f"{sec['secretName']} is mounted as {os.path.basename(path)}")
                check(key in secrets.get(sec["secretName"], set()),
                      f"{cw}: {flag} {path}: Secret {sec['secretName']} has no key {key} "
                      f"(has {sorted(secrets.get(sec['secretName'], []))})")
    if not check(set(daemons) == {"coordinator", "worker"},
                 f"want a coordinator and a worker workload, got {sorted(daemons)}"):
        return
    cw, cc, camap, clabels = daemons["coordinator"]
    check(cw["kind"] == "StatefulSet", "the coordinator must be the StatefulSet")
    check(daemons["worker"][0]["kind"] == "Deployment", "workers must be a Deployment")
    check(bool(daemons["worker"][1].get("resources", {}).get("requests")),
          "the worker container needs resource requests")
    cports = {p["name"]: p["containerPort"] for p in cc["ports"]}
    for sname, svc in services.items():
        sel = svc["spec"]["selector"]
        check(all(clabels.get(k) == v for k, v in sel.items()),
              f"Service {sname}: selector {sel} does not select the coordinator pods {clabels}")
        for p in svc["spec"]["ports"]:
            check(p["targetPort"] in cports, f"Service {sname}: targetPort {p['targetPort']} "
                  f"is not a coordinator port {cports}")
    headless = services.get(cw["spec"]["serviceName"])
    check(headless is not None and headless["spec"].get("clusterIP") == "None",
          f"StatefulSet serviceName {cw['spec']['serviceName']} is not a headless Service")
    m = re.fullmatch(r"tcp://([^:]+):(\d+)", daemons["worker"][2].get("--connect", ""))
    if check(m is not None, "worker --connect is not tcp://SERVICE:PORT"):
        svc = services.get(m.group(1))
        if check(svc is not None, f"worker --connect {m.group(0)}: no Service {m.group(1)}"):
            target = [p["targetPort"] for p in svc["spec"]["ports"] if p["port"] == int(m.group(2))]
            check(target == ["workers"], f"worker --connect {m.group(0)}: port {m.group(2)} of "
                  f"Service {m.group(1)} does not reach the coordinator's workers port")
    worker_name = daemons["worker"][0]["metadata"]["name"]
    scalers = by_kind.get("HorizontalPodAutoscaler", []) + by_kind.get("ScaledObject", [])
    check(len(scalers) >= 1, "no HorizontalPodAutoscaler / ScaledObject")
    for rel, s in scalers:
        check(s["spec"]["scaleTargetRef"]["name"] == worker_name,
              f"{rel}: scales {s['spec']['scaleTargetRef']['name']}, not {worker_name}")
        if s["kind"] == "HorizontalPodAutoscaler":
            used = {mt["external"]["metric"]["name"] for mt in s["spec"]["metrics"]
                    if mt["type"] == "External"}
        else:
            used = {n for t in s["spec"]["triggers"]
                    for n in re.findall(r"lodge_[a-z_]+", t["metadata"]["query"])}
        check(bool(used) and used <= metric_names,
              f"{rel}: metrics {sorted(used)} are not all exported by the coordinator")
        check("lodge_segments_queued" in used, f"{rel}: does not scale on lodge_segments_queued")
    print(f"manifests_test: k8s: {len(docs)} documents checked")


def check_compose(src, flags):
    path = os.path.join(src, "deploy", "container", "compose.yaml")
    (c,) = load_all(path)
    svcs = c["services"]
    daemons = {}
    for name, s in svcs.items():
        daemon, amap = check_daemon_args(f"compose {name}", s.get("command", []), flags)
        if daemon:
            daemons[daemon] = (name, s, amap)
            mounts = [v.split(":")[1] for v in s.get("volumes", [])]
            for flag in ("--model", "--store", "--output-dir"):
                if flag in amap and amap[flag] != ":memory:":
                    check(on_mount(amap[flag], mounts),
                          f"compose {name}: {flag} {amap[flag]} is on no volume")
    if not check(set(daemons) == {"coordinator", "worker"}, "compose: want coordinator + worker"):
        return
    cname, csvc, camap = daemons["coordinator"]
    wname, wsvc, wamap = daemons["worker"]
    check(wamap["--connect"] == f"tcp://{cname}:{bind_port(camap['--workers-bind'])}",
          f"compose: worker --connect {wamap['--connect']} is not the coordinator's workers bind")
    published = {int(p.split(":")[1]) for p in csvc.get("ports", [])}
    check(bind_port(camap["--clients-bind"]) in published, "compose: clients port not published")
    build = csvc["build"]
    dockerfile = os.path.normpath(os.path.join(os.path.dirname(path), build["context"],
                                               build["dockerfile"]))
    check(os.path.exists(dockerfile), f"compose: build.dockerfile {dockerfile} does not exist")
    check(wsvc.get("image") == csvc.get("image"), "compose: worker and coordinator images differ")
    check(wsvc.get("deploy", {}).get("replicas", 1) >= 2, "compose: want N >= 2 workers")
    print(f"manifests_test: compose: {len(svcs)} services checked")


def check_dockerfile(src, binaries):
    path = os.path.join(src, "deploy", "container", "Dockerfile")
    stages = []  # [(name, [lines])]
    with open(path) as f:
        text = re.sub(r"\\\n", " ", f.read())
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.upper().startswith("FROM "):
            m = re.match(r"FROM\s+\S+(?:\s+AS\s+(\S+))?", line, re.I)
            stages.append((m.group(1), []))
        elif stages:
            stages[-1][1].append(line)
    if not check(len(stages) >= 2, f"{path}: want a multi-stage build"):
        return
    with open(os.path.join(src, ".ci", "run")) as f:
        ci_uses = "deploy/install-deps.sh" in f.read()
    check(ci_uses, ".ci/run does not run deploy/install-deps.sh")
    build_lines = " ".join(stages[0][1])
    check(re.search(r"RUN .*deploy/install-deps\.sh", build_lines) is not None,
          f"{path}: the build stage does not run deploy/install-deps.sh")
    runtime = stages[-1][1]
    users = [ln.split()[1] for ln in runtime if ln.upper().startswith("USER ")]
    check(bool(users) and users[-1].split(":")[0] not in ("root", "0"),
          f"{path}: the runtime stage runs as root (USER {users})")
    check(any("--from=" + stages[0][0] in ln for ln in runtime),
          f"{path}: the runtime stage copies nothing from the build stage")
    check(not any("install-deps.sh" in ln or "-dev" in ln for ln in runtime),
          f"{path}: the runtime stage installs build dependencies (it should be slim)")
    entry = [ln for ln in runtime if ln.upper().startswith("ENTRYPOINT")]
    check(bool(entry), f"{path}: no ENTRYPOINT")
    with open(os.path.join(src, "deploy", "container", "lodge-entrypoint")) as f:
        ep = f.read()
    for daemon in ("coordinator", "worker"):
        check(re.search(rf"{daemon}\).*exec /usr/local/bin/lodge-{daemon}", ep) is not None,
              f"lodge-entrypoint does not dispatch {daemon}")
    runtime_text = " ".join(runtime)
    for pkg in runtime_packages(binaries):
        check(re.search(rf"(?<![\w.-]){re.escape(pkg)}(?![\w.-])", runtime_text) is not None,
              f"{path}: the runtime stage lacks {pkg}, which the built binaries link")
    print(f"manifests_test: Dockerfile: {len(stages)} stages checked")


BASE_IMAGE_PACKAGES = {"libc6", "libgcc-s1", "libstdc++6"}  # in debian:bookworm-slim


def runtime_packages(binaries):
    """Debian packages of the libraries the binaries name in NEEDED (empty without dpkg)."""
    if not all(shutil.which(t) for t in ("readelf", "ldd", "dpkg")):
        print("manifests_test: no readelf/ldd/dpkg: runtime libraries not checked")
        return set()
    files = set()
    for b in binaries:
        needed = re.findall(r"\(NEEDED\).*\[(.+)\]",
                            subprocess.run(["readelf", "-d", b], capture_output=True,
                                           text=True).stdout)
        paths = dict(re.findall(r"^\s*(\S+) => (\S+)",
                                subprocess.run(["ldd", b], capture_output=True, text=True).stdout,
                                re.M))
        files |= {os.path.realpath(paths[lib]) for lib in needed if lib in paths}
    r = subprocess.run(["dpkg", "-S", *sorted(files)], capture_output=True, text=True)
    pkgs = {line.split(":")[0] for line in r.stdout.splitlines() if ":" in line}
    return pkgs - BASE_IMAGE_PACKAGES


def logical_lines(text):
    """(first line number, line) with shell / systemd backslash continuations joined."""
    out, start, cur = [], 1, ""
    for n, line in enumerate(text.splitlines(), 1):
        if not cur:
            start = n
        if line.endswith("\\"):
            cur += line[:-1] + " "
            continue
        out.append((start, cur + line))
        cur = ""
    if cur:
        out.append((start, cur))
    return out


# `lodge-worker" --connect ...`, `/usr/local/bin/lodge-coordinator --model ...`: a daemon run.
DAEMON_RUN = re.compile(r"lodge-(coordinator|worker)[\"']?\s+(--.*)$")
# `LODGE_WORKER_ARGS=--capacity 2 ...`, `LODGE_WORKER_ARGS="--server-key ... --key ..."`.
DAEMON_ARGS = re.compile(r"LODGE_(COORDINATOR|WORKER)_ARGS=[\"']?(--[^\"'`]*)")


def check_scripts(src, flags):
    paths = []
    for pattern in ("slurm/*.sbatch", "systemd/*.service", "slurm/README.md", "systemd/README.md"):
        paths += sorted(glob.glob(os.path.join(src, "deploy", pattern)))
    check(len(paths) >= 5, f"deploy/slurm + deploy/systemd: only {len(paths)} files found")
    runs = 0
    for path in paths:
        rel = os.path.relpath(path, src)
        with open(path) as f:
            lines = logical_lines(f.read())
        for n, line in lines:
            found = [(m.group(1), m.group(2)) for m in DAEMON_RUN.finditer(line)]
            found += [(m.group(1).lower(), m.group(2)) for m in DAEMON_ARGS.finditer(line)]
            for daemon, rest in found:
                runs += 1
                for flag in FLAG.findall(rest):
                    check(flag in flags[daemon], f"{rel}:{n}: lodge-{daemon} has no flag {flag} "
                          f"(see lodge-{daemon} --help)")
    check(runs >= 6, f"deploy/slurm + deploy/systemd: only {runs} daemon command lines found")
    print(f"manifests_test: scripts: {len(paths)} files, {runs} daemon command lines checked")


def main():
    ap = argparse.ArgumentParser()
    add_binary_args(ap)
    ap.add_argument("--source-dir", required=True)
    a = ap.parse_args()
    work = a.work_dir
    fresh_work_dir(a)
    flags = {"coordinator": help_flags(a.coordinator), "worker": help_flags(a.worker)}
    served, metric_names = served_paths_and_metrics(a, work)
    check_k8s(a.source_dir, flags, served, metric_names)
    check_compose(a.source_dir, flags)
    check_dockerfile(a.source_dir, [a.lodge, a.coordinator, a.worker])
    check_scripts(a.source_dir, flags)
    for e in errors:
        print(f"manifests_test: FAIL: {e}")
    if not errors:
        print("manifests_test: PASSED")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
