#!/usr/bin/env bash
# Fidelity of Quill's skills against the peer pipeline on the shipped sets: prints the
# README's quality table (score.py's summary.ratio, start/end error in mm).
#   bash bench/quality.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/common.sh
out=$(mktemp -d)
score() { $PY bench/peers/score.py "$1" "$2" | $PY -c "import json,sys; s=json.load(sys.stdin)['summary']; print(f\"{s['ratio']:.3f} ({s['start_mm']:.1f}/{s['end_mm']:.1f})\")"; }
table "| set | peer K=3 | peer K=5 | peer K=10 | quill gmm | quill ggmm (default) |"
table "|---|---|---|---|---|---|"
for f in u6c38_n3 u53e3_n3 u4eba_n3 u6c38_n7 u53e3_n7 u4eba_n7; do
  row="| $f"
  for k in 3 5 10; do
    $PY bench/peers/peer_baseline.py data/$f.json --components $k --repeats 1 --out $out/peer.json >/dev/null
    row="$row | $(score data/$f.json $out/peer.json)"
  done
  $learner learn data/$f.json -q "${learn_config[@]}" --model gmm --out $out/gmm.json
  $learner learn data/$f.json -q "${learn_config[@]}" --out $out/ggmm.json
  row="$row | $(score data/$f.json $out/gmm.json) | $(score data/$f.json $out/ggmm.json) |"
  table "$row"
done
publish quality
