#!/usr/bin/env bash
# Runs every fuzz target in fuzz/ (cargo fuzz, libFuzzer) for SECONDS each and prints, per
# target, the executions, their rate, the corpus size and the crashes. Fails on the first
# crash, leaving its input under fuzz/artifacts/TARGET/ (rerun it with
# `cargo fuzz run -s none TARGET fuzz/artifacts/TARGET/crash-...` from fuzz/).
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
# cargo-fuzz is installed from crates.io when missing. It needs nightly features, which the
# stable toolchain allows with RUSTC_BOOTSTRAP=1. The sanitizer is off: the code is safe
# Rust, so the bugs to find are panics (overflow checks and debug assertions are on), and
# uninstrumented runs are several times faster.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
export RUSTC_BOOTSTRAP=1
export CARGO_TARGET_DIR="${QUILL_FUZZ_TARGET_DIR:-$HOME/.cache/quill-fuzz-target}"
command -v cargo-fuzz >/dev/null || cargo install -q cargo-fuzz --version 0.13.2 --locked
cd fuzz
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < <(cargo fuzz list)
build_log=$(mktemp)
cargo fuzz build -s none >"$build_log" 2>&1 || { cat "$build_log"; exit 1; }
rm -f "$build_log"
# Inputs that grow the corpus are kept outside the clone, so that later runs start further.
corpora="${QUILL_FUZZ_CORPUS:-$HOME/.cache/quill-fuzz-corpus}"
printf '%-20s %12s %10s %8s %8s\n' target executions "exec/s" corpus crashes
status=0
for target in "${targets[@]}"; do
  corpus="$corpora/$target"
  mkdir -p "$corpus" "seeds/$target" "artifacts/$target"
  log=$(mktemp)
  code=0
  # A learn per input is milliseconds, so that target gets a longer time per input.
  timeout_per_input=10
  case "$target" in learn_small | learn_json) timeout_per_input=30 ;; esac
  cargo fuzz run -s none "$target" "$corpus" "seeds/$target" -- \
    -max_total_time="$seconds" -timeout="$timeout_per_input" -rss_limit_mb=4096 \
    -max_len=65536 -print_final_stats=1 -close_fd_mask=3 >"$log" 2>&1 || code=$?
  runs=$(grep -oE "stat::number_of_executed_units: *[0-9]+" "$log" | grep -oE "[0-9]+$" || echo 0)
  rate=$(grep -oE "stat::average_exec_per_sec: *[0-9]+" "$log" | grep -oE "[0-9]+$" || echo 0)
  size=$(find "$corpus" -type f | wc -l)
  crashes=0
  if [ $code -ne 0 ]; then crashes=1; status=1; fi
  printf '%-20s %12s %10s %8s %8s\n' "$target" "$runs" "$rate" "$size" "$crashes"
  if [ $code -ne 0 ]; then
    echo "--- $target failed (exit $code):"; grep -vE "^#[0-9]+" "$log" | tail -n 40
  fi
  rm -f "$log"
done
exit $status
