#!/usr/bin/env bash
# Cost of a rerun recording of the 永 skill with its three demos (viewer/benches/recording.rs,
# criterion): time and size, written into their section of docs/benchmarks.md.
#   bash bench/recording.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp)
trap 'rm -f "$out"' EXIT
# `--workspace`, not `-p`: see bench/common.sh.
cargo bench -q --workspace --bench recording 2>/dev/null | tee "$out"
{ echo '```'; grep -E 'record|time:|bytes|kB|size' "$out"; echo '```'; } | python3 bench/publish.py recording
