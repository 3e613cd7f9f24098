#!/usr/bin/env bash
# Reproduces paper Tables 3 and 4 with the scripted brain (offline): collect, train, evaluate.
# Usage: scripts/reproduce-tables.sh [OUT_DIR] (default: tables/). Every stage resumes when run
# again. Sizes by environment: DEMOS (50 per task), EPOCHS (10), EPISODES (20 per task).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-tables}
demos=${DEMOS:-50}
epochs=${EPOCHS:-10}
episodes=${EPISODES:-20}
bash scripts/libtorch.sh >/dev/null
export OMP_WAIT_POLICY=PASSIVE
cargo build --release --locked --bin bbsea
b=./target/release/bbsea

# Table 3: the eight tasks, distilled policy against the data-collection policy on the same seeds.
$b collect --tasks suites/table3.json --demos-per-task "$demos" --max-attempts $((demos * 2)) --out "$out/table3/demos"
$b train --data "$out/table3/demos" --out "$out/table3/policy" --epochs "$epochs"
$b eval --policy "$out/table3/policy" --primitives --tasks suites/table3.json --episodes "$episodes" --out "$out/table3/eval"

# Table 4: policies trained on the 10 and 30 tasks of appendix D, zero-shot on 4 unseen tasks.
for n in 10 30; do
  $b collect --tasks suites/train$n.json --demos-per-task "$demos" --max-attempts $((demos * 2)) --out "$out/table4/demos$n"
  $b train --data "$out/table4/demos$n" --out "$out/table4/policy$n" --epochs "$epochs"
  $b eval --policy "$out/table4/policy$n" --zero-shot --tasks suites/table4.json --episodes "$episodes" --out "$out/table4/eval$n"
done
echo "tables: $out/table3/eval/eval.md, $out/table4/eval10/eval.md, $out/table4/eval30/eval.md"
