#!/usr/bin/env bash
# Fidelity on fresh draws of the demonstration generator, so that a change is judged on more
# than the six shipped sets: for each seed, the generator (bench/hanzi/generate.py, the one
# that made data/) writes 3- and 7-demo sets of 一二人口永木; Quill (ggmm and gmm, defaults)
# and the peer pipeline (K = 3, 5, 10) learn each, and score.py scores them, beside the floor a
# skill sampled in time can reach: the DTW-aligned demos averaged at each time
# (lfd/examples/aligned_mean.rs). Prints one line per set and a summary. Needs npm (for
# hanzi-writer-data 2.0.1, the geometry) and the peers' virtualenv (bench/peers/setup.sh).
#   bash bench/quality-fresh.sh [SEED ...]        (default seeds 2000 3000 4000)
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${*:-2000 3000 4000}
source bench/common.sh
# lfd's aligned_mean example, built with `--workspace` as common.sh builds (see there).
cargo build --release -q --workspace --examples
aligned_mean=${CARGO_TARGET_DIR:-target}/release/examples/aligned_mean
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm install -s --no-audit --no-fund hanzi-writer-data@2.0.1 >/dev/null)
summary() { $PY -c "import json,sys; s=json.load(sys.stdin)['summary']; print(f\"{s['ratio']:.4f} {s['start_mm']:.3f} {s['end_mm']:.3f}\")"; }
rows="$work/rows"
: >"$rows"
for seed in $seeds; do
  mkdir -p "$work/s$seed"
  $PY bench/hanzi/generate.py --chars 一二人口永木 --demos 3 7 --seed "$seed" --level 1.0 \
    --data-dir "$work/node_modules/hanzi-writer-data" --out "$work/s$seed" >/dev/null
  for f in "$work/s$seed"/u*_n*.json; do
    row="$seed $(basename "$f" .json)"
    for k in 3 5 10; do
      $PY bench/peers/peer_baseline.py "$f" --components "$k" --repeats 1 --out "$work/peer.json" >/dev/null
      row="$row $($PY bench/peers/score.py "$f" "$work/peer.json" | summary | cut -d' ' -f1)"
    done
    for model in ggmm gmm; do
      "$learner" learn "$f" -q "${learn_config[@]}" --model "$model" --out "$work/skill.json"
      row="$row $($PY bench/peers/score.py "$f" "$work/skill.json" | summary)"
    done
    "$aligned_mean" "$f" >"$work/mean.json"
    row="$row $($PY bench/peers/score.py "$f" "$work/mean.json" | summary | cut -d' ' -f1)"
    echo "$row" | tee -a "$rows"
  done
done
# Columns: seed set peer3 peer5 peer10 ggmm start end gmm start end aligned-mean
table_lines < <(awk '
  { best = $3; if ($4 < best) best = $4; if ($5 < best) best = $5
    g = ($2 ~ /_n3$/) ? 3 : 7
    n[g]++; peer[g] += best; q[g] += $6; m[g] += $9; s[g] += $7; e[g] += $8
    if ($6 <= best) win[g]++
    if ($6 <= 0.9 * best) win9[g]++
    if ($6 <= $9) overgmm[g]++
    floor[g] += $12; if ($6 <= $12) overfloor[g]++ }
  END {
    for (g = 3; g <= 7; g += 4)
      printf "- %d demos, %d sets: mean ratio ggmm %.3f, gmm %.3f, best peer K %.3f, aligned mean %.3f; ggmm <= best peer on %d, <= 0.9 x best peer on %d, <= gmm on %d, <= aligned mean on %d; mean start/end %.2f/%.2f mm\n",
        g, n[g], q[g] / n[g], m[g] / n[g], peer[g] / n[g], floor[g] / n[g], win[g], win9[g], overgmm[g], overfloor[g], s[g] / n[g], e[g] / n[g]
  }' "$rows")
publish quality-fresh
