# lodge.cpp container image: one image, both daemons (and the `lodge` CLI).
#   build:  docker build -f deploy/container/Dockerfile -t lodge:latest .      (repository root)
#           (podman build works the same; BASE may name a locally made image, e.g. one from
#           `debootstrap bookworm` + `podman import`, where no registry is reachable)
#   run:    docker run lodge:latest coordinator --model /models/m.safetensors ...
#           docker run lodge:latest worker --connect tcp://coordinator:5555 --model ...
#           docker run lodge:latest lodge status        (any other command runs as given)
# Stage 1 builds with the same dependency script as .ci/run (deploy/install-deps.sh); stage 2 is
# Debian slim with only the run-time libraries, running as the unprivileged user `lodge`
# (uid 10001) with its state in the volume /var/lib/lodge.
ARG BASE=debian:bookworm-slim

FROM ${BASE} AS build
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
RUN /src/deploy/install-deps.sh && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DLODGE_BUILD_TESTS=OFF \
      -DLODGE_BUILD_BENCHMARKS=OFF \
 && cmake --build /build -j"$(nproc)" --target lodge lodge-coordinator lodge-worker \
 && install -D -m 0755 /build/cli/lodge /build/coordinator/lodge-coordinator \
      /build/worker/lodge-worker deploy/container/lodge-entrypoint -t /opt/lodge/bin

FROM ${BASE} AS runtime
# ffmpeg renders --video outputs; `--build-arg RUNTIME_EXTRA=` leaves it out (a smaller image).
ARG RUNTIME_EXTRA=ffmpeg
# The shared libraries the three binaries link (their NEEDED entries; libc6, libgcc-s1 and
# libstdc++6 are in the base image). tests/deploy/manifests_test.py
# checks this list against the built binaries.
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libdnnl2 libfmt9 libgomp1 libprotobuf32 libsleef3 libsndfile1 libspdlog1.10 libsqlite3-0 \
      libssl3 \
      libyaml-0-2 libzip4 libzmq5 \
      ca-certificates ${RUNTIME_EXTRA} \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/lodge --create-home lodge
COPY --from=build /opt/lodge/bin/ /usr/local/bin/
USER 10001:10001
WORKDIR /var/lib/lodge
VOLUME ["/var/lib/lodge"]
# workers (ZeroMQ), clients (ZeroMQ), Prometheus /metrics + /healthz (HTTP)
EXPOSE 5555 5556 9464
ENTRYPOINT ["/usr/local/bin/lodge-entrypoint"]
CMD ["coordinator", "--help"]
