#!/usr/bin/env bash
# Speed of Quill against the peers on this machine: `quill-server learn` of 永 timed as a
# process (hyperfine), the peer pipeline's in-process total_ms, and the EM alone against
# scikit-learn on the same 7,000 points (see lfd/benches/). Needs hyperfine.
#   bash bench/speed.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/common.sh
json=$(mktemp)
hyperfine -N -w 5 -r 50 --export-json "$json" \
  "$bin learn data/u6c38_n3.json -q --model gmm --components 5 --out /dev/null" \
  "$bin learn data/u6c38_n3.json -q --out /dev/null" >/dev/null
$PY -c "
import json,sys
for r in json.load(open(sys.argv[1]))['results']:
    print(f\"quill process median {r['median']*1e3:.1f} ms: {r['command'].split('learn ')[1]}\")" "$json"
# Numpy runs slower with these set; the peers are measured at their best.
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY bench/peers/peer_baseline.py data/u6c38_n3.json --components 5 --repeats 10 --out /dev/null | sed 's/^/peer K=5 stages (ms): /'
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 5 | sed 's/^/sklearn EM K=5, 100 iterations: /'
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 4 --stretch 3 --tol 1e-3 --iterations 200 | sed 's/^/sklearn EM K=4 (stretched, default tol): /'
env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE $PY lfd/benches/sklearn_em.py --components 4 --stretch 3 --iterations 10 | sed 's/^/sklearn EM K=4 (stretched), 10 iterations: /'
cargo bench -q -p quill-lfd --bench learning 2>/dev/null | grep -E "^[a-z].*time:|^ +time:|^[a-z_/0-9]+$" || true
