#!/usr/bin/env bash
# The project's one check: formatting, lints, every test. `.ci/run` calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
# The optimisation core builds without the simulator (DESIGN: campaigns, broker and store are
# the simulator's clients through one evaluator interface, never its dependants).
cargo clippy -p pushoff-server --lib --no-default-features -- -D warnings
# The Python examples are tested with the Python Zenoh binding of the workspace's zenoh
# (tests/tests/python_clients.rs), in a virtual environment of its own under target/.
# The live view is tested with a Python WebSocket client (tests/tests/live_view.rs).
ZENOH_PY=1.10.2
WEBSOCKETS_PY=15.0.1
if ! target/python/bin/python3 -c "import importlib.metadata as m, sys; sys.exit(m.version('eclipse-zenoh') != '$ZENOH_PY' or m.version('websockets') != '$WEBSOCKETS_PY')" 2>/dev/null; then
  rm -rf target/python
  python3 -m venv target/python
  target/python/bin/pip install --quiet --disable-pip-version-check "eclipse-zenoh==$ZENOH_PY" "websockets==$WEBSOCKETS_PY"
fi
PUSHOFF_PYTHON="$PWD/target/python/bin/python3" cargo test --workspace
