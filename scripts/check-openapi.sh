#!/usr/bin/env bash
# Starts quill-server on a free loopback port, fetches /openapi.json and validates it with
# openapi-spec-validator. Usage: scripts/check-openapi.sh PYTHON (with the validator installed).
set -euo pipefail
cd "$(dirname "$0")/.."
py=${1:-python3}
# `--workspace`: the features the test build resolved, so that nothing is rebuilt.
cargo build --release -q --workspace --bin quill-server
bin=${CARGO_TARGET_DIR:-target}/release/quill-server
dir=$(mktemp -d)
port=$("$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
"$bin" serve --listen "127.0.0.1:$port" --data-dir "$dir" --zenoh off >"$dir/log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/healthz" >/dev/null && break; sleep 0.1; done
curl -sf "http://127.0.0.1:$port/openapi.json" -o "$dir/openapi.json"
"$py" -c "
import json, sys
from openapi_spec_validator import validate
doc = json.load(open(sys.argv[1]))
validate(doc)
print('openapi.json valid:', doc['openapi'], len(doc['paths']), 'paths')
" "$dir/openapi.json"
