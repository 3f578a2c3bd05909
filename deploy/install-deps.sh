#!/usr/bin/env bash
# Installs every build, test and run-time dependency of lodge.cpp on a fresh Debian 12
# (bookworm) machine. Run as root. Idempotent. Everything comes from Debian packages; nothing
# is downloaded at build or run time.
#   --deploy-tests  also the daemons the deployment tests run for real (tests/deploy: Slurm,
#                   munge, Prometheus; ~350 MB, so not in a default dev install; .ci/run
#                   passes it; without them those tests report SKIPPED with the reason).
#   --ci-tools      also clang-format-14 for .ci/check-format (implied by --deploy-tests, the
#                   CI path).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends \
  build-essential cmake ninja-build pkg-config git ca-certificates \
  libeigen3-dev libsleef-dev \
  libdnnl-dev \
  libsndfile1-dev \
  libspdlog-dev libfmt-dev \
  libcli11-dev nlohmann-json3-dev \
  libsqlite3-dev libzip-dev libyaml-dev libssl-dev zlib1g-dev \
  libzmq3-dev cppzmq-dev libprotobuf-dev protobuf-compiler \
  libgtest-dev \
  ffmpeg python3 python3-numpy
# tests/deploy/manifests_test.py parses the Kubernetes/compose YAML.
apt-get install -y -q --no-install-recommends python3-yaml
if [ "${1:-}" = "--deploy-tests" ]; then
  apt-get install -y -q --no-install-recommends slurm-wlm munge prometheus
fi
if [ "${1:-}" = "--deploy-tests" ] || [ "${1:-}" = "--ci-tools" ]; then
  apt-get install -y -q --no-install-recommends clang-format-14  # .ci/check-format
fi
# libFuzzer and the sanitizer runtimes for .ci/sanitize (tests/fuzz; Debian's clang 14);
# llvm-14 holds llvm-symbolizer-14, which turns sanitizer reports into file:line stacks;
# libomp-14-dev is clang's OpenMP (common/nn links OpenMP; gcc's libgomp serves gcc only).
apt-get install -y -q --no-install-recommends clang-14 clang libclang-rt-14-dev llvm-14 \
  libomp-14-dev
