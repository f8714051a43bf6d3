#!/usr/bin/env bash
# API fuzzing: schemathesis against the server's own /openapi.json. Starts `quill-server
# serve` (SQLite, Zenoh off; with a write token, or with none under `open`) on a free
# loopback port, seeds one skill with a
# learned model so that rollouts and model reads reach real code, then lets schemathesis
# generate requests for SECONDS. Fails on any 5xx, any response the document does not
# describe (status, content type, headers, body schema), any schema-invalid request that is
# accepted, and any panic in the server's log.
# The document declares bearer security exactly when the server has tokens, so both ways are
# checked against what the server really does.
#   bash scripts/api-fuzz.sh [SECONDS] [PYTHON] [guarded|open]
# PYTHON must have schemathesis (`pip install schemathesis`); the default is CI's venv.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
py=${2:-$HOME/.cache/quill-ci-venv/bin/python}
mode=${3:-guarded}
case "$mode" in guarded | open) ;; *) echo "mode must be guarded or open, not $mode" >&2; exit 2 ;; esac
st="$(dirname "$py")/schemathesis"
[ -x "$st" ] || "$py" -m pip install -q schemathesis
# `--workspace`: the features the test build resolved, so that nothing is rebuilt.
cargo build --release -q --workspace --bin quill-server
bin=${CARGO_TARGET_DIR:-target}/release/quill-server
dir=$(mktemp -d)
port=$("$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
token=api-fuzz-$RANDOM$RANDOM
tokens="rw:$token"
[ "$mode" = open ] && tokens=""
QUILL_TOKENS="$tokens" "$bin" serve --listen "127.0.0.1:$port" --data-dir "$dir" --zenoh off >"$dir/server.log" 2>&1 &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$dir"' EXIT
base="http://127.0.0.1:$port"
auth=(-H "Authorization: Bearer $token")
headers="headers = { Authorization = \"Bearer $token\" }"
if [ "$mode" = open ]; then auth=(); headers=""; fi
for _ in $(seq 100); do curl -sf "$base/healthz" >/dev/null && break; sleep 0.1; done
json() { "$py" -c 'import json,sys; print(json.load(sys.stdin)[sys.argv[1]])' "$1"; }
skill=$(curl -sf "${auth[@]}" -H 'content-type: application/json' -d '{"name": "永"}' "$base/v1/skills" | json id)
curl -sf "${auth[@]}" -H 'content-type: application/json' --data-binary @data/u6c38_n3.json "$base/v1/skills/$skill/demos" >/dev/null
job=$(curl -sf "${auth[@]}" -H 'content-type: application/json' -d '{"model": "gmm", "components": 3}' "$base/v1/skills/$skill/jobs" | json id)
until curl -sf "${auth[@]}" "$base/v1/jobs/$job" | grep -q '"succeeded"'; do sleep 0.1; done
# Two runs. The first pins the seeded skill's id on the routes where a learned model
# matters (rollouts, model, jobs, demos), without the stateful phase, which would delete it;
# the second is the whole API with schemathesis's own ids and the links it follows.
cat >"$dir/seeded.toml" <<TOML
$headers
[[operations]]
include-path-regex = '^/v1/skills/\{id\}/(rollouts|model|jobs|demos)$'
parameters = { "path.id" = "$skill" }
TOML
cat >"$dir/whole.toml" <<TOML
$headers
TOML
echo "schemathesis $("$st" --version | awk '{print $NF}') against $base/openapi.json for ${seconds}s, $mode server (seeded skill $skill)"
status=0
# positive_data_acceptance is left out on purpose: a demonstration's rules (time strictly
# increasing, at least 8 samples, one dimension throughout) cannot be said in JSON Schema,
# so schema-valid bodies are rightly refused with 422. The event stream stays open until its
# job ends, so it is tested in server/tests/server/http_api.rs instead.
run() { # NAME CONFIG SECONDS [OPTIONS...]
  local name=$1 config=$2 time=$3; shift 3
  local code=0
  "$st" --config-file "$config" run "$base/openapi.json" \
    --checks all --exclude-checks positive_data_acceptance \
    --exclude-path '/v1/jobs/{job}/events' \
    --max-time "$time" --request-timeout 30 --workers 2 --seed "${QUILL_FUZZ_SEED:-1}" \
    "$@" >"$dir/$name.txt" 2>&1 || code=$?
  if [ $code -ne 0 ]; then cat "$dir/$name.txt"; status=1; fi
  echo "$name: $(grep -E '^ +[0-9]+ generated' "$dir/$name.txt" | tr -s ' ' || true)" \
    "$(grep -oE "[0-9.]+s =+$" "$dir/$name.txt" | tr -d ' =' || true)"
}
run seeded "$dir/seeded.toml" $((seconds / 3 + 1)) --phases coverage,fuzzing \
  --include-path-regex '^/v1/skills/\{id\}/(rollouts|model|jobs)$'
run whole "$dir/whole.toml" $((seconds - seconds / 3))
if grep -q "panicked" "$dir/server.log"; then
  echo "the server panicked:"; grep -A5 "panicked" "$dir/server.log" | head -40; status=1
fi
curl -sf "$base/healthz" >/dev/null || { echo "the server is down after the run"; status=1; }
exit $status
