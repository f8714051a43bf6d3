# Sourced by the bench scripts that compare against the peers (from the repository root):
# sets PY to the peers' Python (making its virtualenv on first use) and bin to a freshly
# built release quill-server.
venv=${PEERS_VENV:-$HOME/.cache/quill-peers-venv}
[ -x "$venv/bin/python" ] || bash bench/peers/setup.sh >/dev/null
PY=$venv/bin/python
cargo build --release -q -p quill-server
bin=${CARGO_TARGET_DIR:-target}/release/quill-server
