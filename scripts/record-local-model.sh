#!/usr/bin/env bash
# Records the local model's answers that the README's "A real small model" figures come from:
# an LLM-driven Table 3 collection (3 attempts a task) and `analyze brain` in text and JSON.
# Needs two OpenAI-compatible servers of the model, one for decompositions ($BBSEA_LLM_URL,
# default :8080) and one for verdicts ($JUDGE_URL, default :8081), each with n_ctx >= 8192
# (see the README). Not part of the tests: they replay what this writes.
set -euo pipefail
cd "$(dirname "$0")/.."
B=./target/release/bbsea
OUT=${1:-local-model}
M=${BBSEA_LLM_MODEL:-qwen2.5-coder-1.5b-instruct}
J=${JUDGE_URL:-http://127.0.0.1:8081}
C=tests/fixtures/cassettes
llm=(--llm record --llm-format json --llm-schema-shape json-object --llm-judge-url "$J" --model "$M" --llm-timeout 900 --llm-retries 1)
mkdir -p "$OUT"
"$B" collect --tasks suites/table3.json --demos-per-task 3 --max-attempts 3 --jobs 1 --out "$OUT/collect" \
  --cassette "$C/qwen-json-table3" "${llm[@]}"
"$B" audit "$OUT/collect" --out "$OUT/collect-audit"
"$B" eval --primitives --baseline idle --tasks suites/table3.json --episodes 1 --record --out "$OUT/episodes"
mkdir -p "$C/qwen-analysis"
cp "$C"/qwen-json-table3/decompose-*.json "$C/qwen-analysis/"
"$B" analyze brain --cassette "$C/qwen-analysis" "${llm[@]}" --compare-formats \
  --scenes scenes/table3_suite.json scenes/default.json scenes/drawer.json --tasks suites/table3.json --seeds 1 \
  --out "$OUT/analysis" \
  --episodes "$OUT"/episodes/rollouts/idle/episodes/00[0-3]-* "$OUT"/episodes/rollouts/primitives/episodes/00[4-7]-*
