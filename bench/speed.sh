#!/usr/bin/env bash
# Speed of Quill against the peers on this machine: `quill learn` of 永 (the lean offline
# binary) timed as a process (hyperfine), beside `quill-server learn` (the same code in the
# server's binary), the peer pipeline's in-process total_ms, and the EM alone against
# scikit-learn on the same 7,000 points (see lfd/benches/), in ROUNDS rounds (default 3);
# writes its section of docs/benchmarks.md. Needs hyperfine (installed from Debian's packages
# when missing, if run as root).
#   bash bench/speed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
needs="hyperfine"
source bench/common.sh
json=$(mktemp)
# Rounds one after the other, Quill and the peer side by side in each: this shared machine's
# speed drifts between minutes, so a ratio means something only within one round.
table "| round | \`quill learn\` 永 3 demos, defaults (process, median of 50) | \`quill-server learn\`, defaults | \`quill learn --model gmm --components 5\` | peer K=5 in-process \`total_ms\` (median of 10) | speed-up: quill / quill-server / gmm |"
table "|---|---|---|---|---|---|"
for round in $(seq "${ROUNDS:-3}"); do
  hyperfine -N -w 5 -r 50 --export-json "$json" \
    "$learner learn data/u6c38_n3.json -q --out /dev/null" \
    "$bin learn data/u6c38_n3.json -q --out /dev/null" \
    "$learner learn data/u6c38_n3.json -q --model gmm --components 5 --out /dev/null" >/dev/null
  # Numpy runs slower with these set; the peers are measured at their best.
  peer=$(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY bench/peers/peer_baseline.py data/u6c38_n3.json --components 5 --repeats 10 --out /dev/null)
  table "$($PY -c "
import json,sys
q=[r['median']*1e3 for r in json.load(open(sys.argv[1]))['results']]
p=json.loads(sys.argv[2])['total_ms']
print(f'| {sys.argv[3]} | {q[0]:.1f} ms | {q[1]:.1f} ms | {q[2]:.1f} ms | {p:.1f} ms | {p/q[0]:.1f}x / {p/q[1]:.1f}x / {p/q[2]:.1f}x |')" "$json" "$peer" "$round")"
done
table ""
table "EM alone against scikit-learn on the same 7,000 points, and the criterion benchmarks of \`lfd/benches/\`:"
table ""
table '```'
table "sklearn EM K=5, 100 iterations: $(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 5)"
table "sklearn EM K=4 (stretched, default tol): $(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 4 --stretch 3 --tol 1e-3 --iterations 200)"
table "sklearn EM K=4 (stretched), 10 iterations: $(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 4 --stretch 3 --iterations 10)"
table_lines < <(cargo bench -q --workspace --bench learning 2>/dev/null | grep -E "^[a-z].*time:|^ +time:|^[a-z_/0-9]+$" || true)
table '```'
publish speed
