#!/usr/bin/env bash
# The test command: installs libtorch when missing, then builds and runs every test in release
# (debug-built physics is ~100x slower). Extra arguments go to `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/libtorch.sh >/dev/null
export OMP_WAIT_POLICY=PASSIVE
cargo test --release --locked "$@"
