#!/bin/sh
# Usage: expect_exit.sh EXIT_CODE REGEX [--writes FILE]... [--] command args...
# Passes if the command exits with EXIT_CODE and its output (stdout and stderr together)
# matches the extended REGEX. Each --writes FILE is deleted before the run and must exist,
# non-empty, after it (so a file left by an earlier run cannot pass the check).
# CTest's PASS_REGULAR_EXPRESSION ignores the exit code and WILL_FAIL passes on a crash; this
# checks both.
want_rc="$1"; regex="$2"; shift 2
writes=""
while [ "$#" -gt 0 ]; do
  case "$1" in
    --writes) rm -f -- "$2"; writes="$writes
$2"; shift 2 ;;
    --) shift; break ;;
    *) break ;;
  esac
done
out=$("$@" 2>&1)
rc=$?
printf '%s\n' "$out"
if [ "$rc" -ne "$want_rc" ]; then echo "expected exit code $want_rc, got $rc" >&2; exit 1; fi
printf '%s\n' "$out" | grep -Eq -- "$regex" || { echo "output does not match: $regex" >&2; exit 1; }
printf '%s\n' "$writes" | while IFS= read -r f; do
  [ -z "$f" ] && continue
  [ -s "$f" ] || { echo "expected $f to be written" >&2; exit 1; }
done
