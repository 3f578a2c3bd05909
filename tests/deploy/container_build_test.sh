#!/usr/bin/env bash
# Builds deploy/container/Dockerfile for real with podman or docker and runs both daemons'
# entrypoints in the image (--help, as the non-root user). Label heavy: the build stage
# compiles the whole project inside the image (tens of minutes on 2 cores). Exits 77 (CTest
# SKIP_RETURN_CODE) with the reason where no container engine can build.
#   container_build_test.sh SOURCE_DIR [BASE_IMAGE]
#   (BASE_IMAGE: e.g. a local `debootstrap bookworm` import where no registry is reachable)
set -euo pipefail
src=${1:?usage: container_build_test.sh SOURCE_DIR [BASE_IMAGE]}
base=${2:-debian:bookworm-slim}
engine=
if command -v podman >/dev/null && podman info >/dev/null 2>&1; then engine=podman
elif command -v docker >/dev/null && docker info >/dev/null 2>&1; then engine=docker
fi
if [ -z "$engine" ]; then
  why="no container engine: podman is not installed or cannot run"
  command -v docker >/dev/null && why="$why; the docker CLI finds no running daemon"
  echo "SKIPPED: $why (install docker.io or podman from Debian to build the image)"
  exit 77
fi
if ! "$engine" image exists "$base" 2>/dev/null && ! "$engine" pull "$base" >/dev/null 2>&1; then
  echo "SKIPPED: base image $base is not available locally and cannot be pulled"
  exit 77
fi
tag=lodge:ctest-$$
trap '"$engine" rmi -f "$tag" >/dev/null 2>&1 || true' EXIT
"$engine" build --build-arg BASE="$base" -f "$src/deploy/container/Dockerfile" -t "$tag" "$src"
uid=$("$engine" run --rm "$tag" id -u)
[ "$uid" != 0 ] || { echo "FAILED: the image runs as root"; exit 1; }
"$engine" run --rm "$tag" coordinator --help | grep -q -- --metrics-bind
"$engine" run --rm "$tag" worker --help | grep -q -- --connect
echo "PASSED: $engine built the image; coordinator and worker entrypoints run as uid $uid"
