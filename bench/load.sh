#!/usr/bin/env bash
# Load on loopback: rollout requests for 永 against `quill-server serve` (SQLite, Zenoh on a
# loopback port, so every rollout is also published) while a learning job runs. Prints wrk's
# throughput and latency percentiles and the job's time to `succeeded`, and writes them into
# its section of docs/benchmarks.md. Needs wrk.
#   bash bench/load.sh [SECONDS] [CONNECTIONS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-10}
connections=${2:-16}
# The workspace's binaries, not `-p quill-server`; QUILL_BIN: a prebuilt one (bench/common.sh).
if [ -n "${QUILL_BIN:-}" ]; then
  bin=$QUILL_BIN
else
  cargo build --release -q --workspace --bins
  bin=${CARGO_TARGET_DIR:-target}/release/quill-server
fi
dir=$(mktemp -d)
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
port=$(free_port)
zport=$(free_port)
cat >"$dir/zenoh.json5" <<JSON
{ mode: "peer", listen: { endpoints: ["tcp/127.0.0.1:$zport"] },
  scouting: { multicast: { enabled: false }, gossip: { enabled: false } } }
JSON
"$bin" serve --listen "127.0.0.1:$port" --data-dir "$dir" --zenoh "$dir/zenoh.json5" >"$dir/log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; rm -rf "$dir"' EXIT
base="http://127.0.0.1:$port"
for _ in $(seq 100); do curl -sf "$base/healthz" >/dev/null && break; sleep 0.1; done
skill=$(curl -sf -X POST "$base/v1/skills" -H 'content-type: application/json' -d '{"name": "永"}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
curl -sf -X POST "$base/v1/skills/$skill/demos" -H 'content-type: application/json' --data-binary @data/u6c38_n3.json >/dev/null
job=$(curl -sf -X POST "$base/v1/skills/$skill/jobs" -H 'content-type: application/json' -d '{}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
until curl -sf "$base/v1/jobs/$job" | grep -q '"succeeded"'; do sleep 0.1; done
# A slower job learns while the load runs (7 demos, K by BIC); QUILL_LOAD_IDLE=1 skips it.
busy=""
if [ -z "${QUILL_LOAD_IDLE:-}" ]; then
  curl -sf -X POST "$base/v1/skills/$skill/demos" -H 'content-type: application/json' --data-binary @data/u6c38_n7.json >/dev/null
  submitted=$(date +%s.%N)
  busy=$(curl -sf -X POST "$base/v1/skills/$skill/jobs" -H 'content-type: application/json' -d '{"components": "auto"}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
fi
cat >"$dir/post.lua" <<'LUA'
wrk.method = "POST"
wrk.body = "{}"
wrk.headers["Content-Type"] = "application/json"
LUA
label() { if [ -n "$1" ]; then echo "a learning job running"; else echo "no job running"; fi; }
{
echo "wrk: POST /v1/skills/{id}/rollouts (永, defaults), $connections connections, ${seconds}s, $(label "$busy")"
wrk -t2 -c"$connections" -d"${seconds}s" --latency -s "$dir/post.lua" "$base/v1/skills/$skill/rollouts" | grep -E "Requests/sec|Latency|50%|75%|90%|99%|Non-2xx|Socket errors|requests in"
if [ -n "$busy" ]; then
  until curl -sf "$base/v1/jobs/$busy" | grep -qE '"(succeeded|failed)"'; do sleep 0.2; done
  echo "first learning job (永, 10 demos, components auto) from submission to $(curl -sf "$base/v1/jobs/$busy" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])'): $(python3 -c "import time; print(f'{time.time() - $submitted:.1f}')") s"
fi
# The same at a fixed offered rate (hey: 4 workers × 135/s = 540 rollouts/s), so that the
# latency is that of a server keeping up rather than of a saturated queue.
if command -v hey >/dev/null; then
  second=""
  if [ -n "$busy" ]; then
    second=$(curl -sf -X POST "$base/v1/skills/$skill/jobs" -H 'content-type: application/json' -d '{"components": "auto", "seed": 1}' | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
    until curl -sf "$base/v1/jobs/$second" | grep -q '"running"'; do sleep 0.05; done
  fi
  echo "hey: 540 rollouts/s offered (4 workers × 135/s), ${seconds}s, $(label "$second")"
  hey -z "${seconds}s" -c 4 -q 135 -m POST -T application/json -d '{}' "$base/v1/skills/$skill/rollouts" \
    | grep -E "Requests/sec|Slowest|Average| 50%| 90%| 99%|\[2|\[4|\[5"
  if [ -n "$second" ]; then
    echo "the second job was $(curl -sf "$base/v1/jobs/$second" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])') when hey ended"
  fi
fi
} | tee "$dir/report"
# Its section of docs/benchmarks.md: the report as printed.
{ echo '```'; cat "$dir/report"; echo '```'; } | python3 bench/publish.py load
