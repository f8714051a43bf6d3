#!/usr/bin/env bash
# Fault runs against Quill's real programs on loopback (tests/src/bin/quill-reliability):
# the server SIGKILLed at random moments during uploads and jobs, the Zenoh router SIGKILLed
# and restarted under a server and a bridge, and a robot whose joint state goes stale while
# it writes. Each prints its figures and fails on a lost or duplicated record, a robot not
# seen again, a rollout not written, or a bridge that does not stop.
#   bash scripts/faults.sh [SERVER_CYCLES] [ROUTER_CYCLES] [STALE_CYCLES] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
server_cycles=${1:-20}
router_cycles=${2:-10}
stale_cycles=${3:-10}
seed=${4:-1}
# The workspace's test build makes the programs and the harness (the README's test command
# builds the same), so nothing is rebuilt with other features.
log=$(mktemp)
cargo test --workspace --release --no-run -q 2>"$log" || { cat "$log"; exit 1; }
rm -f "$log"
bin=${CARGO_TARGET_DIR:-target}/release/quill-reliability
"$bin" kill-server --cycles "$server_cycles" --seed "$seed"
"$bin" restart-router --cycles "$router_cycles" --seed "$seed"
"$bin" stale-robot --cycles "$stale_cycles" --seed "$seed"
