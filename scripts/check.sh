#!/usr/bin/env bash
# The project's one check: formatting, lints, every test. `.ci/run` calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
# Clippy lints our crates while the tests build: clippy-driver is the compiler of the workspace's
# own crates (RUSTC_WORKSPACE_WRAPPER, what `cargo clippy` sets) and the dependencies are built
# once, by rustc, for the tests. `cargo clippy --workspace --all-targets -- -D warnings` gives the
# same findings but type-checks every dependency a second time first (3 min 50 s of a cold check
# on 2 cores, 2026-12-23). CLIPPY_ARGS is how `cargo clippy` hands `-- -D warnings` to the driver.
CLIPPY_DRIVER="$(rustc --print sysroot)/bin/clippy-driver"
if [[ ! -x "$CLIPPY_DRIVER" ]]; then
  CLIPPY_DRIVER="$(command -v clippy-driver || true)"
fi
if [[ -z "$CLIPPY_DRIVER" ]]; then
  echo "check.sh: no clippy-driver beside rustc ($(rustc --print sysroot)/bin) or on PATH: rustup component add clippy" >&2
  exit 1
fi
export RUSTC_WORKSPACE_WRAPPER="$CLIPPY_DRIVER"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"
# Every target (libraries, binaries, tests, benches, examples), built and linted.
cargo test --workspace --all-targets --no-run
# The optimisation core builds without the simulator (DESIGN: campaigns, broker and store are
# the simulator's clients through one evaluator interface, never its dependants): the server's
# library without its `sim` feature, so without the pushoff-sim dependency. pushoff-sim is built
# beside it only so that the dependencies' features are the workspace's and nothing is rebuilt.
cargo test -p pushoff-server -p pushoff-sim --no-default-features --lib --no-run
# The Python examples are tested with the Python Zenoh binding of the workspace's zenoh
# (tests/tests/python_clients.rs), in a virtual environment of its own under target/.
# The live view is tested with a Python WebSocket client (tests/tests/live_view.rs).
# The robot TOML's JSON Schema is checked with an independent validator (tests/tests/robot_schema.rs).
ZENOH_PY=1.10.2
WEBSOCKETS_PY=15.0.1
JSONSCHEMA_PY=4.26.0
if ! target/python/bin/python3 -c "import importlib.metadata as m, sys; sys.exit(m.version('eclipse-zenoh') != '$ZENOH_PY' or m.version('websockets') != '$WEBSOCKETS_PY' or m.version('jsonschema') != '$JSONSCHEMA_PY')" 2>/dev/null; then
  rm -rf target/python
  python3 -m venv target/python
  target/python/bin/pip install --quiet --disable-pip-version-check "eclipse-zenoh==$ZENOH_PY" "websockets==$WEBSOCKETS_PY" "jsonschema==$JSONSCHEMA_PY"
fi
PUSHOFF_PYTHON="$PWD/target/python/bin/python3" cargo test --workspace
