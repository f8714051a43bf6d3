#!/usr/bin/env bash
# Inverse kinematics on the TRAC-IK protocol (10,000 random configurations within the limits,
# full pose at 1e-5 m and rad, seed at mid-range) for every shipped arm, Quill's solver beside
# the `k` crate's, from `cargo bench --bench ik` (robot-bridge/benches/ik.rs); writes the
# tables it prints into their section of docs/benchmarks.md.
#   bash bench/ik.sh
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(mktemp)
trap 'rm -f "$out"' EXIT
# `--workspace`, not `-p`: see bench/common.sh.
cargo bench -q --workspace --bench ik 2>/dev/null | tee "$out"
grep -E '^(TRAC-IK protocol|\|)' "$out" | sed 's/^\(TRAC-IK protocol.*\)$/\n\1\n/' \
  | python3 bench/publish.py ik
