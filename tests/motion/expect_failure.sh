#!/bin/sh
# Usage: expect_failure.sh EXIT_CODE REGEX command args...
# Passes if the command exits with EXIT_CODE and its stderr matches the extended REGEX.
want_rc="$1"; regex="$2"; shift 2
err=$("$@" 2>&1 >/dev/null)
rc=$?
printf '%s\n' "$err"
if [ "$rc" -ne "$want_rc" ]; then echo "expected exit code $want_rc, got $rc" >&2; exit 1; fi
printf '%s\n' "$err" | grep -Eq -- "$regex" || { echo "stderr does not match: $regex" >&2; exit 1; }
