#!/usr/bin/env bash
# Starts a throwaway PostgreSQL cluster on 127.0.0.1 for the tests and prints its URL.
#   eval "$(bash scripts/postgres-test-cluster.sh start)"   # exports QUILL_TEST_POSTGRES
#   bash scripts/postgres-test-cluster.sh stop
# Installs Debian's postgresql package when no server binaries are present. Run as root.
set -euo pipefail
# The server runs as `postgres`, which may not enter the caller's directory (a clone under a
# private `chmod 700` parent): every command runs from / instead.
cd /
port=${QUILL_PG_PORT:-55432}
dir=${QUILL_PG_DIR:-/tmp/quill-pg-$port}
bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
case "${1:-start}" in
  start)
    if [ -z "$bin" ] || [ ! -x "$bin/initdb" ]; then
      apt-get update -qq >&2
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >&2
      bin=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
    fi
    if [ -f "$dir/postmaster.pid" ]; then
      su postgres -c "$bin/pg_ctl -D $dir -m immediate stop" >&2 || true
    fi
    rm -rf "$dir"
    mkdir -p "$dir"
    chown postgres "$dir"
    su postgres -c "$bin/initdb -D $dir -A trust -U postgres" >/dev/null
    su postgres -c "$bin/pg_ctl -D $dir -l $dir/log -o '-c listen_addresses=127.0.0.1 -p $port -k $dir -c fsync=off' -w start" >&2
    echo "export QUILL_TEST_POSTGRES=postgres://postgres@127.0.0.1:$port/postgres"
    ;;
  stop)
    [ -n "$bin" ] && su postgres -c "$bin/pg_ctl -D $dir -m fast stop" >&2 || true
    rm -rf "$dir"
    ;;
esac
