#!/usr/bin/env bash
# The main job on the built-in defaults (offline, no API key): installs libtorch and the sentence
# encoder when missing, builds bbsea in release and runs `bbsea run`. Extra arguments go to `bbsea run`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/libtorch.sh >/dev/null
# The pretrained sentence encoder the default recipe reads tasks with (sha256-checked, once).
BBSEA_TEXT_MODEL=$(bash scripts/text-model.sh)
export BBSEA_TEXT_MODEL OMP_WAIT_POLICY=PASSIVE
cargo build --release --locked --bin bbsea
exec ./target/release/bbsea run "$@"
