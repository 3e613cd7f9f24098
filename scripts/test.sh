#!/usr/bin/env bash
# The test command: installs libtorch when missing, then builds and runs every test in release
# (debug-built physics is ~100x slower). Extra arguments go to `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/libtorch.sh >/dev/null
# The independent MCAP reader and Foxglove's official schemas, for the interoperability test.
if ! .venv/bin/python -c 'import mcap, foxglove_schemas_protobuf' 2>/dev/null; then
  .venv/bin/python -m pip install -q --disable-pip-version-check mcap==1.6.0 foxglove-schemas-protobuf==0.4.0 >&2
fi
export OMP_WAIT_POLICY=PASSIVE
cargo test --release --locked "$@"
