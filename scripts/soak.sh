#!/usr/bin/env bash
# The soak (tests/src/bin/quill-reliability/soak.rs): mixed traffic (rollouts, model and
# skill reads, uploads, jobs) from CLIENTS concurrent clients against `quill-server serve`
# (SQLite, Zenoh through a router) for SECONDS, at most MAX_REQUESTS requests. Prints
# throughput, p50/p99/max latency per kind, errors, and the server's resident memory after
# the warm-up, at most and at the end; fails on any error or on memory growth over
# RSS_GROWTH_MIB.
#   bash scripts/soak.sh [SECONDS] [CLIENTS] [MAX_REQUESTS] [RSS_GROWTH_MIB]
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
cargo test --workspace --release --no-run -q 2>"$log" || { cat "$log"; exit 1; }
rm -f "$log"
"${CARGO_TARGET_DIR:-target}/release/quill-reliability" soak \
  --seconds "${1:-300}" --clients "${2:-8}" --max-requests "${3:-1000000}" --rss-growth-mib "${4:-64}"
