#!/usr/bin/env bash
# Learning at scale: `quill learn` (defaults, the whole process: median of hyperfine
# runs) and its peak RSS, beside the peer pipeline at K = 5 (its in-process total_ms, median
# of 3, and its process's peak RSS), against the number of demos (3, 10, 30, 100, 300 of 永,
# bench/hanzi/generate.py --seed 4242) and against the sampling rate (the 10-demo set
# resampled to 100 Hz, 250 Hz and 1 kHz by bench/scale/resample.py, plus the 1 kHz set with
# `--align normalize`). Prints a table, the fitted growth exponents, and writes the log-log
# plot docs/figures/scale.png; last, a job on the 100-demo set through `quill-server serve`
# (SQLite, one worker), from submission to `succeeded` (bench/scale/server_job.py). Needs npm
# (hanzi-writer-data 2.0.1) and hyperfine (installed when missing, if run as root).
#   bash bench/scale.sh
set -euo pipefail
cd "$(dirname "$0")/.."
needs="hyperfine npm"
source bench/common.sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && npm install -s --no-audit --no-fund hanzi-writer-data@2.0.1 >/dev/null)
"$PY" bench/hanzi/generate.py --chars 永 --demos 3 10 30 100 300 --seed 4242 \
  --data-dir "$work/node_modules/hanzi-writer-data" --out "$work" >/dev/null
for rate in 100 250 1000; do
  "$PY" bench/scale/resample.py "$work/u6c38_n10.json" "$work/rate$rate.json" --rate "$rate"
done
peer() { # file -> "total_ms peak_kb"
  local stats
  stats=$(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE /usr/bin/time -f "%M" -o "$work/peer.rss" \
    "$PY" bench/peers/peer_baseline.py "$1" --components 5 --repeats 3 --out /dev/null)
  echo "$(echo "$stats" | "$PY" -c "import json,sys; print(f\"{json.load(sys.stdin)['total_ms']:.0f}\")") $(cat "$work/peer.rss")"
}
quill() { # file [options] -> "median_ms peak_kb"
  local f=$1; shift
  hyperfine -N -w 1 -r "${RUNS:-10}" --export-json "$work/h.json" "$learner learn $f -q --out /dev/null $*" >/dev/null
  /usr/bin/time -f "%M" -o "$work/quill.rss" "$learner" learn "$f" -q --out /dev/null "$@"
  echo "$("$PY" -c "import json,sys; print(f\"{json.load(open(sys.argv[1]))['results'][0]['median']*1e3:.0f}\")" "$work/h.json") $(cat "$work/quill.rss")"
}
rows="$work/rows"
: >"$rows"
row() { # series label file [quill options]
  local series=$1 label=$2 f=$3; shift 3
  local samples q p
  samples=$("$PY" -c "import json,sys; print(sum(len(s['t']) for d in json.load(open(sys.argv[1]))['demos'] for s in d['strokes']))" "$f")
  q=$(quill "$f" "$@")
  if [ $# -eq 0 ]; then p=$(peer "$f"); else p="- -"; fi
  echo "$series $label $samples $q $p" | tee -a "$rows" >/dev/null
}
for n in 3 10 30 100 300; do row demos "$n" "$work/u6c38_n$n.json"; done
for rate in 100 250 1000; do row rate "${rate}Hz" "$work/rate$rate.json"; done
row rate-normalize 1000Hz "$work/rate1000.json" --align normalize
table "| series | set | samples | Quill ms | Quill peak MB | peer K=5 ms | peer peak MB | speed-up |"
table "|---|---|---|---|---|---|---|---|"
table_lines < <(awk '{ qmb = $5 / 1024; if ($6 == "-") { printf "| %s | %s | %d | %d | %.0f | - | - | - |\n", $1, $2, $3, $4, qmb }
       else printf "| %s | %s | %d | %d | %.0f | %d | %.0f | %.1fx |\n", $1, $2, $3, $4, qmb, $6, $7 / 1024, $6 / $4 }' "$rows")
table ""
table_lines < <("$PY" bench/scale/plot.py "$rows" docs/figures/scale.png | grep -v '^wrote ' | sed 's/^/- /')
table ""
table "$("$PY" bench/scale/server_job.py "$bin" "$work/u6c38_n100.json" --jobs 5 | tail -1 | sed 's/^/A job on the 100 demos through the server: /')"
publish scale
