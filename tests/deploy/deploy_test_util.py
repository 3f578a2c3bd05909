"""Shared helpers of the deployment tests (tests/deploy/*_test.py): CTest skip protocol, the
binaries folder the deploy scripts expect (LODGE_BIN), a tiny random bundle, test songs.

SKIP is CTest's SKIP_RETURN_CODE for these tests: the test printed "SKIPPED: <reason>".
"""
import os
import shutil
import socket
import subprocess
import sys
import time

SKIP = 77


def skip(reason):
    print(f"SKIPPED: {reason}", flush=True)
    sys.exit(SKIP)


def add_binary_args(parser):
    parser.add_argument("--lodge", required=True)
    parser.add_argument("--coordinator", required=True)
    parser.add_argument("--worker", required=True)
    parser.add_argument("--work-dir", required=True)


def fresh_work_dir(args):
    """Empties args.work_dir and links the three binaries into <work>/bin (for LODGE_BIN)."""
    shutil.rmtree(args.work_dir, ignore_errors=True)
    bin_dir = os.path.join(args.work_dir, "bin")
    os.makedirs(bin_dir)
    for name, path in (("lodge", args.lodge), ("lodge-coordinator", args.coordinator),
                       ("lodge-worker", args.worker)):
        os.symlink(os.path.abspath(path), os.path.join(bin_dir, name))
    return bin_dir


def free_ports(n):
    """Ports the kernel picked for port 0 (closed again: the caller's daemon binds them)."""
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def tiny_model(lodge, path):
    subprocess.run([lodge, "convert", "--random", "--preset", "tiny", "-o", path], check=True)
    return path


def make_song(path, seconds, frequency):
    """A synthetic song (beeping sine, stereo WAV) as in the README's quick start."""
    if shutil.which("ffmpeg") is None:
        skip("no ffmpeg to make the test songs (deploy/install-deps.sh installs it)")
    subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-f", "lavfi", "-i",
                    f"sine=frequency={frequency}:beep_factor=4:duration={seconds}", "-ac", "2",
                    path], check=True)
    return path


def wait_for(what, pred, deadline_s, log):
    """Polls pred() until it is true (True) or deadline_s passed (False, logged)."""
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.2)
    log(f"timed out after {deadline_s} s waiting for {what}")
    return False
