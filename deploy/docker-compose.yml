# fixvise: Redis (broker), PostgreSQL (the store), the HTTP API, N workers and beat.
#   fixvise keys new --env-file deploy/api.env     # once: an API key; the file holds its digest
#   docker compose -f deploy/docker-compose.yml up --build --scale worker=4
# Every setting is an environment variable (deploy/README.md). The inbox and any drop
# folder submitted by path must be visible at the same path in every container. Without
# deploy/api.env the stack still starts; the API then refuses writes.
x-fixvise-env: &fixvise-env
  FIXVISE_DATABASE_URL: postgresql+psycopg://fixvise:fixvise@postgres:5432/fixvise
  FIXVISE_BROKER_URL: redis://redis:6379/0
  FIXVISE_INBOX: /inbox
  FIXVISE_KIT: ${FIXVISE_KIT:-/kits/metric-10.json}
  FIXVISE_PROFILE_LAYER: ${FIXVISE_PROFILE_LAYER:-PROFILE}
  FIXVISE_CHORD_TOL: ${FIXVISE_CHORD_TOL:-0.05}
  FIXVISE_CHUNK_ITEMS: ${FIXVISE_CHUNK_ITEMS:-8}
  FIXVISE_TASK_SOFT_TIME_LIMIT: ${FIXVISE_TASK_SOFT_TIME_LIMIT:-1500}
  FIXVISE_TASK_TIME_LIMIT: ${FIXVISE_TASK_TIME_LIMIT:-1800}
  # no FIXVISE_VISIBILITY_TIMEOUT: it follows the hard time limit (+ 120 s), deploy/README.md
  FIXVISE_SCAN_SCHEDULE: ${FIXVISE_SCAN_SCHEDULE:-0 2 * * *}
  FIXVISE_WORKER_CONCURRENCY: ${FIXVISE_WORKER_CONCURRENCY:-0}

x-fixvise: &fixvise
  build: {context: .., dockerfile: deploy/Dockerfile}
  image: fixvise:latest
  environment: *fixvise-env
  volumes:
    - "${FIXVISE_INBOX_HOST:-./inbox}:/inbox"
    - "${FIXVISE_KITS_HOST:-../examples/kits}:/kits:ro"  # kits (FIXVISE_KIT is one of them)
  restart: unless-stopped
  depends_on:
    migrate: {condition: service_completed_successfully}
    redis: {condition: service_healthy}

services:
  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    healthcheck: {test: ["CMD", "redis-cli", "ping"], interval: 5s, retries: 10}
    volumes: [redis-data:/data]
  postgres:
    image: postgres:16
    environment: {POSTGRES_USER: fixvise, POSTGRES_PASSWORD: fixvise, POSTGRES_DB: fixvise}
    healthcheck: {test: ["CMD", "pg_isready", "-U", "fixvise"], interval: 5s, retries: 10}
    volumes: [pg-data:/var/lib/postgresql/data]
  migrate:
    image: fixvise:latest
    build: {context: .., dockerfile: deploy/Dockerfile}
    environment: *fixvise-env
    command: ["sh", "-c", "fixvise db upgrade --db \"$$FIXVISE_DATABASE_URL\""]
    depends_on: {postgres: {condition: service_healthy}}
  api:
    <<: *fixvise
    command: ["fixvise", "serve", "--host", "0.0.0.0", "--port", "8000"]  # issue 8's HTTP API
    ports: ["8000:8000"]
    env_file:  # FIXVISE_API_KEYS_SHA256 etc., made by `fixvise keys new --env-file`
      - {path: ./api.env, required: false}
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=3)"]
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 20s
  worker:
    <<: *fixvise
    command: ["fixvise", "worker"]
    deploy: {replicas: 2}
    stop_grace_period: 60s  # a worker finishes its current chunk on SIGTERM
  beat:
    <<: *fixvise
    # the schedule's state (last run times) survives a restart on its own volume
    command: ["fixvise", "nightly", "--", "--schedule=/beat/celerybeat-schedule"]
    volumes:
      - "${FIXVISE_INBOX_HOST:-./inbox}:/inbox"
      - "${FIXVISE_KITS_HOST:-../examples/kits}:/kits:ro"
      - beat-data:/beat
    deploy: {replicas: 1}

volumes:
  redis-data:
  pg-data:
  beat-data:
