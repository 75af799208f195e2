# The servers the integration tests expect, for machines where scripts/services cannot
# install them (not Debian or Ubuntu): PostgreSQL on 127.0.0.1:5432 (role postgres, trust
# auth, database test) and Redis on 127.0.0.1:6379 without persistence.
#   docker compose -f deploy/test-servers.yml up -d --wait
#   docker compose -f deploy/test-servers.yml down
# The viewer test also needs a chromium on the PATH.
services:
  postgres:
    image: postgres:16
    environment: {POSTGRES_HOST_AUTH_METHOD: trust, POSTGRES_DB: test}
    ports: ["127.0.0.1:5432:5432"]
    healthcheck: {test: ["CMD", "pg_isready", "-U", "postgres"], interval: 2s, retries: 30}
  redis:
    image: redis:7
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    ports: ["127.0.0.1:6379:6379"]
    healthcheck: {test: ["CMD", "redis-cli", "ping"], interval: 2s, retries: 30}
