#!/usr/bin/env bash
# The project's one check: formatting, lints, every test. `.ci/run` calls exactly this.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
# The Python examples are tested with the Python Zenoh binding of the workspace's zenoh
# (tests/tests/python_clients.rs), in a virtual environment of its own under target/.
ZENOH_PY=1.10.2
if ! target/python/bin/python3 -c "import importlib.metadata as m, sys; sys.exit(m.version('eclipse-zenoh') != '$ZENOH_PY')" 2>/dev/null; then
  rm -rf target/python
  python3 -m venv target/python
  target/python/bin/pip install --quiet --disable-pip-version-check "eclipse-zenoh==$ZENOH_PY"
fi
PUSHOFF_PYTHON="$PWD/target/python/bin/python3" cargo test --workspace
