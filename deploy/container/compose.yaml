# One coordinator and N workers on one host (docker compose / podman-compose), from the
# repository root:
#   lodge convert ... -o models/lodge.safetensors          # or --random --preset full
#   mkdir -p output && sudo chown 10001:10001 output     # the containers run as uid 10001
#   docker compose -f deploy/container/compose.yaml up -d --build --scale worker=4
#   LODGE_COORDINATOR=tcp://localhost:5556 lodge submit song.wav
# Volumes: ./models (read-only, the bundle; every container runs the same file, so the
# coordinator and workers agree on its SHA-256), ./output (the coordinator's job outputs) and
# the named volume lodge-state (the SQLite job store: jobs survive a restart).
name: lodge
services:
  coordinator:
    build:
      context: ../..
      dockerfile: deploy/container/Dockerfile
    image: lodge:latest
    command: ["coordinator", "--model", "/models/lodge.safetensors",
              "--workers-bind", "tcp://*:5555", "--clients-bind", "tcp://*:5556",
              "--metrics-bind", "0.0.0.0:9464",
              "--store", "/var/lib/lodge/jobs.db", "--output-dir", "/output"]
    ports:
      - "5556:5556"   # clients (lodge submit/status/get)
      - "9464:9464"   # Prometheus /metrics
    volumes:
      - ../../models:/models:ro
      - ../../output:/output
      - lodge-state:/var/lib/lodge
    healthcheck:
      test: ["CMD", "lodge", "list", "--coordinator", "tcp://localhost:5556"]
      interval: 10s
      timeout: 5s
      retries: 3
    stop_grace_period: 30s
    restart: unless-stopped
  worker:
    image: lodge:latest
    command: ["worker", "--connect", "tcp://coordinator:5555",
              "--model", "/models/lodge.safetensors", "--capacity", "1", "--threads", "2"]
    volumes:
      - ../../models:/models:ro
    depends_on:
      - coordinator
    deploy:
      replicas: 2
    stop_grace_period: 30s
    restart: unless-stopped
volumes:
  lodge-state:
