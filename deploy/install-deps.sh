#!/usr/bin/env bash
# Installs every build, test and run-time dependency of lodge.cpp on a fresh Debian 12
# (bookworm) machine. Run as root. Idempotent. Everything comes from Debian packages; nothing
# is downloaded at build or run time.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends \
  build-essential cmake ninja-build pkg-config git ca-certificates \
  libeigen3-dev libopenblas-dev libsleef-dev \
  libdnnl-dev \
  libsndfile1-dev libsoxr-dev \
  libspdlog-dev libfmt-dev \
  libcli11-dev nlohmann-json3-dev \
  libsqlite3-dev libzip-dev libyaml-dev libssl-dev zlib1g-dev \
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler \
  libgtest-dev libgmock-dev libbenchmark-dev \
  ffmpeg python3 python3-numpy
