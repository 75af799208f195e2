#!/usr/bin/env bash
# Two Celery workers and beat against the local Redis and PostgreSQL.
#
#   deploy/local-cluster.sh start     migrate the store, start worker1, worker2 and beat
#   deploy/local-cluster.sh stop      stop them (TERM, then KILL after 10 s)
#   deploy/local-cluster.sh status    list what runs
#
# Settings are the FIXVISE_* environment variables (deploy/README.md); defaults here:
# FIXVISE_DATABASE_URL=postgresql+psycopg://postgres@127.0.0.1:5432/test,
# FIXVISE_BROKER_URL=redis://127.0.0.1:6379/0. Script-only variables:
# FIXVISE_CLUSTER_DIR (pid, log and beat files; default ./.cluster),
# FIXVISE_WORKER_POOL (celery pool, default solo: one task per worker process),
# FIXVISE_CLUSTER_WORKERS (how many workers, default 2),
# FIXVISE_NO_BEAT=1 (start the workers only), FIXVISE_PYTHON (the interpreter).
# The workers and beat serve this one store (its queue, fixvise.<store id>): a cluster
# of another store may share the broker. The integration tests
# (tests/test_jobs_celery.py) use this script.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${FIXVISE_PYTHON:-$ROOT/.venv/bin/python}
RUN=${FIXVISE_CLUSTER_DIR:-$PWD/.cluster}
POOL=${FIXVISE_WORKER_POOL:-solo}
export FIXVISE_DATABASE_URL=${FIXVISE_DATABASE_URL:-postgresql+psycopg://postgres@127.0.0.1:5432/test}
export FIXVISE_BROKER_URL=${FIXVISE_BROKER_URL:-redis://127.0.0.1:6379/0}
export PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}"
mkdir -p "$RUN"

alive() { [ -f "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

start_one() {  # name, command...
  local name=$1; shift
  if alive "$RUN/$name.pid"; then echo "$name already runs (pid $(cat "$RUN/$name.pid"))"; return; fi
  nohup "$@" >>"$RUN/$name.log" 2>&1 </dev/null &
  echo $! >"$RUN/$name.pid"
  echo "$name started (pid $!, log $RUN/$name.log)"
}

case "${1:-start}" in
  start)
    "$PY" -c "import redis, os; redis.Redis.from_url(os.environ['FIXVISE_BROKER_URL']).ping()" \
      || { echo "Redis at $FIXVISE_BROKER_URL is unreachable" >&2; exit 1; }
    "$PY" -m fixvise.cli db upgrade --db "$FIXVISE_DATABASE_URL"
    for w in $(seq "${FIXVISE_CLUSTER_WORKERS:-2}"); do
      start_one "worker$w" "$PY" -m fixvise.cli worker -- -n "worker$w@%h" --pool="$POOL" \
        --concurrency=1 --without-gossip --without-mingle
    done
    if [ "${FIXVISE_NO_BEAT:-0}" != 1 ]; then
      start_one beat "$PY" -m fixvise.cli nightly -- --schedule="$RUN/beat-schedule"
    fi
    ;;
  stop)
    for f in "$RUN"/*.pid; do
      [ -e "$f" ] || continue
      name=$(basename "$f" .pid)
      if alive "$f"; then
        pid=$(cat "$f"); kill -TERM "$pid" 2>/dev/null || true
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
        echo "$name stopped"
      fi
      rm -f "$f"
    done
    ;;
  status)
    for f in "$RUN"/*.pid; do
      [ -e "$f" ] || continue
      name=$(basename "$f" .pid)
      if alive "$RUN/$name.pid"; then echo "$name: running (pid $(cat "$RUN/$name.pid"))"
      else echo "$name: stopped"; fi
    done
    ;;
  *) echo "usage: $0 start|stop|status" >&2; exit 2 ;;
esac
