# Sourced by the bench scripts that compare against the peers (from the repository root):
# checks (or installs) the tools the script lists in `needs`, sets PY to the peers' Python
# (making its virtualenv on first use), bin to a freshly built release quill-server and
# learner to the lean `quill` binary beside it (what the learning benchmarks time); `table`
# and `publish` write docs/benchmarks.md.
# `need TOOL`: a tool the script runs (its Debian package has its name), installed from
# Debian's packages when it is missing and this shell may (root), or a clear stop before
# anything is built.
need() {
  command -v "$1" >/dev/null && return
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing $1 (apt-get install $1)" >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$1" >/dev/null \
      || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$1" >/dev/null; }
  fi
  command -v "$1" >/dev/null || { echo "$0 needs $1: install it (Debian: apt-get install $1)" >&2; exit 1; }
}
# The tools the sourcing script names in `needs`, before anything is built.
for tool in ${needs:-}; do need "$tool"; done
venv=${PEERS_VENV:-$HOME/.cache/quill-peers-venv}
[ -x "$venv/bin/python" ] || bash bench/peers/setup.sh >/dev/null
PY=$venv/bin/python
# The whole workspace's binaries, not `-p quill-server`: a build of one package unifies
# features differently and rebuilds shared dependencies in place, twice over with `cargo test`.
# QUILL_BIN (the server) and QUILL_LEARN_BIN (`quill`, or any binary with its `learn`, such as
# an older quill-server) benchmark binaries already built (another commit's, say) instead.
if [ -n "${QUILL_BIN:-}" ]; then
  bin=$QUILL_BIN
  learner=${QUILL_LEARN_BIN:-$QUILL_BIN}
else
  cargo build --release -q --workspace --bins
  # Then `quill` again, linked statically (`cargo build-quill`, see .cargo/config.toml): the
  # binary the learning benchmarks time, as README's "Running it" builds it.
  cargo -q build-quill
  bin=${CARGO_TARGET_DIR:-target}/release/quill-server
  learner=${QUILL_LEARN_BIN:-${CARGO_TARGET_DIR:-target}/release/quill}
fi
# QUILL_LEARN_CONFIG (a `learn --config` JSON object) scores the learning scripts' Quill
# columns with that configuration instead of the defaults, to try a change of settings on
# every set the scripts score; such a run only prints, so that docs/benchmarks.md keeps the
# defaults' figures.
learn_config=()
if [ -n "${QUILL_LEARN_CONFIG:-}" ]; then
  learn_config=(--config "$QUILL_LEARN_CONFIG")
  export BENCH_PUBLISH=0
  echo "Quill learns with --config '$QUILL_LEARN_CONFIG' (not published)" >&2
fi
# What a script prints with `table` goes to its standard output and, at the end,
# `publish NAME` writes it into its section of docs/benchmarks.md (bench/publish.py).
table_file=$(mktemp)
table() { printf '%s\n' "$*" | tee -a "$table_file"; }
# `table` of every line of standard input.
table_lines() { while IFS= read -r line; do table "$line"; done; }
publish() { "$PY" bench/publish.py "$1" <"$table_file"; rm -f "$table_file"; }
