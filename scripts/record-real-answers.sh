#!/usr/bin/env bash
# Records real answers of a local OpenAI-compatible model into the test cassette, for the
# answer corpus. Needs an OpenAI-compatible server (e.g. llama-cpp-python serving Qwen2.5-Coder-1.5B-Instruct) on $BBSEA_LLM_URL.
# Not part of the tests: they replay what this wrote.
set -uo pipefail
cd "$(dirname "$0")/.."
C=${CASSETTE:-tests/fixtures/cassettes/qwen2.5-coder-1.5b}
M=${BBSEA_LLM_MODEL:-qwen2.5-coder-1.5b-instruct-q4_k_m.gguf}
U=${BBSEA_LLM_URL:-http://127.0.0.1:8080}
B=./target/release/bbsea
common=(--llm record --cassette "$C" --model "$M" --llm-url "$U" --max-tokens 384 --llm-timeout 900 --llm-retries 0 --width 160 --height 120)
run() { echo "== $*"; "$B" "$@" "${common[@]}" || echo "(exit $?)"; }
run propose --out /tmp/bbsea-real-propose-default.json
run propose --scene scenes/table3.json --out /tmp/bbsea-real-propose-table3.json
for t in "push the bowl towards the rear" "close the drawer" "move the green block into the open drawer" "launch the green block using the catapult"; do
  run decompose --scene scenes/table3.json --task "$t"
done
run decompose --task "move the red block into the bowl"
run judge --scene tests/fixtures/scenes/block_beside_bowl.json --after tests/fixtures/scenes/block_in_bowl.json --task "move the green block into the bowl"
run judge --scene tests/fixtures/scenes/block_beside_bowl.json --after tests/fixtures/scenes/block_beside_bowl.json --task "move the green block into the bowl"
