#!/usr/bin/env bash
# Reproduces paper Tables 3, 4 and 5 with the scripted brain (offline): collect, train, evaluate.
# Usage: scripts/reproduce-tables.sh [3|4|5|all] [OUT_DIR] (default: all, tables/). Every stage
# resumes when run again. Sizes by environment:
#   DEMOS3 (200 demonstrations per task, the paper's), EPISODES3 (40 per task, the paper's),
#   STEPS3 (gradient steps of Table 3's policy; default: recipes/table3.json's) and SELECT3 (validation rollouts per task
#   that choose Table 3's checkpoint among the last 5 epochs, 10; 0: the last epoch) for Table 3;
#   DEMOS (50 per task), EPISODES (20 per task) and STEPS (gradient steps; default:
#   recipes/table45.json's) for Tables 4, 5;
#   STEPS5 (gradient steps at batch 64 of Table 5's second protocol, 1000; its first is the
#   paper's, one pass over the demonstrations at batch 256);
#   NOISE (DART set-point noise while collecting; default: each recipe's); TEXT (Table 4's policy families,
#   space-separated: `words` and `minilm` — Tables 4–5's recipe with the word bag and with the
#   pretrained sentence encoder, scripts/text-model.sh — `distances` and `distances-words`,
#   the zero-shot recipe with the sentence encoder and with the word bag, and `distances-object`,
#   the zero-shot recipe with the sentence encoder reading "object" where each name was; `both`
#   is `words minilm`, `all`, the default, all five: the first two side by side on one
#   collection and seeds, the last three on their own collection and seeds); STEPS4Z (gradient steps of the
#   zero-shot recipe; default: recipes/zero-shot.json's, the paper's ~2.5 M samples at batch 64); DEMOS4Z (demonstrations
#   per task of the zero-shot recipe's own collection of appendix D, 200: the paper's);
#   PUSHES4Z (demonstrations per task of suites/push-sizes.json that the zero-shot recipe trains
#   on beside it, 100); EPISODES4Z (zero-shot episodes per task of the zero-shot recipe, 40:
#   the paper's); SEEDS4 (the training seeds of the 60-task policies of the `words` family,
#   `0 1 2`) and SEEDS4Z (those of the `distances` and `distances-object` families, `0 1 2 3`): one run to the next
#   differs by more than most recipe changes, so the cell is their mean, and the seeds also act
#   as one seed ensemble. The zero-shot recipe's 60-task policies (the word bag's, and the
#   sentence encoder's seed 0 and ensemble) are also evaluated on suites/train60-paraphrases.json
#   and on the same tasks in their own words (`eval --own-words`), 20 episodes a task.
set -euo pipefail
cd "$(dirname "$0")/.."
which=${1:-all}
out=${2:-tables}
case "$which" in 3 | 4 | 5 | all) ;; *) echo "usage: $0 [3|4|5|all] [OUT_DIR]" >&2; exit 2 ;; esac
demos3=${DEMOS3:-200}
episodes3=${EPISODES3:-40}
steps3=${STEPS3:-}
select3=${SELECT3:-10}
demos=${DEMOS:-50}
episodes=${EPISODES:-20}
steps=${STEPS:-}
steps5=${STEPS5:-1000}
noise=${NOISE:-}
text=${TEXT:-all}
steps4z=${STEPS4Z:-}
seeds4=${SEEDS4:-0 1 2}
seeds4z=${SEEDS4Z:-0 1 2 3}
demos4z=${DEMOS4Z:-200}
pushes4z=${PUSHES4Z:-100}
episodes4z=${EPISODES4Z:-40}
case "$text" in both) text="words minilm" ;; all) text="words minilm distances distances-words distances-object" ;; esac
read -r -a families <<<"$text"
for f in "${families[@]}"; do
  case "$f" in words | minilm | distances | distances-words | distances-object) ;;
    *) echo "TEXT must list words, minilm, distances, distances-words and/or distances-object (or be both or all), not $f" >&2
      exit 2 ;; esac
done
bash scripts/libtorch.sh >/dev/null
BBSEA_TEXT_MODEL=${BBSEA_TEXT_MODEL:-$(bash scripts/text-model.sh)}
export BBSEA_TEXT_MODEL
export OMP_WAIT_POLICY=PASSIVE
cargo build --release --locked --bin bbsea
b=./target/release/bbsea

# The recipes are files (recipes/*.json: each says what it is and where its figures are); a
# family of Table 4 is a recipe with one field set (`--set`). The zero-shot recipe trains on
# suites/push-sizes.json's collection as well as appendix D's.
recipe=(--recipe recipes/table3.json)
# Further collections every training of a family reads beside its own (`--data` again).
more_data=()

# Trains DATA into CKPT by the recipe, for a budget of BUDGET gradient steps over its epochs
# when BUDGET is set (else the recipe's), then any further flags.
train() {
  local data=$1 ckpt=$2 budget=$3
  shift 3
  local steps=()
  [[ -n $budget ]] && steps=(--steps-per-epoch $((budget / 20)))
  $b train --data "$data" "${more_data[@]}" --out "$ckpt" "${recipe[@]}" "${steps[@]}" "$@"
}

# Evaluates the policy flags (`--policy` repeated) on suites/train60-paraphrases.json into
# DIR/paraphrases and on the same tasks in their own words into DIR/own-words, 20 episodes a
# task from seed 2,000,000 (neither Table 4's nor the collection's seeds).
paraphrases() {
  local dir=$1
  shift
  $b eval "$@" --tasks suites/train60-paraphrases.json --episodes 20 --seed-base 2000000 --out "$dir/paraphrases"
  $b eval "$@" --own-words --tasks suites/train60-paraphrases.json --episodes 20 --seed-base 2000000 \
    --out "$dir/own-words"
}

# Collects N demonstrations a task of SUITE into DIR (3N attempts at most) with the current
# recipe's noise and cameras (its first two words: `--recipe FILE`), and rewords its tasks.
collect() {
  local suite=$1 dir=$2 n=$3
  local noise_flag=()
  [[ -n $noise ]] && noise_flag=(--noise "$noise")
  $b collect "${recipe[@]:0:2}" --tasks "$suite" --demos-per-task "$n" --max-attempts $((n * 3)) "${noise_flag[@]}" --out "$dir"
  # The tasks' rewordings, for a recipe that trains on them (train.rewordings): offline, the
  # scripted brain answers with a real model's recorded ones (rewordings/*.json).
  [[ -f $dir/rewordings.json ]] || $b paraphrase --data "$dir"
}

if [[ $which == 3 || $which == all ]]; then
  # Table 3: the eight tasks, the distilled policy against the data-collection policy on the
  # same evaluation seeds (1,000,000 on; collection uses 0 on).
  collect suites/table3.json "$out/table3/demos" "$demos3"
  policy3=$out/table3/policy
  if [[ $select3 != 0 ]]; then
    # The checkpoint is chosen by rollouts on validation seeds (2,000,000 on), never these.
    train "$out/table3/demos" "$policy3" "$steps3" --select suites/table3.json --select-episodes "$select3"
    policy3=$policy3/best
  else
    train "$out/table3/demos" "$policy3" "$steps3"
  fi
  $b eval --policy "$policy3" --primitives --tasks suites/table3.json --episodes "$episodes3" \
    --out "$out/table3/eval"
  # The same policy on the tasks in other people's words (written by hand before training), on
  # the first 20 of the same evaluation seeds.
  for s in table3-paraphrases table3-paraphrases-test; do
    $b eval --policy "$policy3" --tasks "suites/$s.json" --episodes 20 --out "$out/table3/$s"
  done
fi

if [[ $which == 4 || $which == all ]]; then
  # Table 4: policies trained on appendix D's first 10, 30 and 60 tasks, zero-shot on the four
  # unseen tasks; the data-collection policy on the same seeds is its last column.
  for family in "${families[@]}"; do
    # Each family's policies: the word bag keeps the old directory names, the others a suffix;
    # the zero-shot recipe has its own collection, of the paper's 200 demonstrations per task.
    data=$out/table4/demos60 per_task=$demos seeds=$seeds4 ep=$episodes
    more_data=()
    case "$family" in
      words) recipe=(--recipe recipes/table45.json) budget=$steps suffix= ;;
      minilm) recipe=(--recipe recipes/table45.json --set policy.text_encoder=minilm) budget=$steps suffix=-minilm ;;
      distances*) recipe=(--recipe recipes/zero-shot.json) budget=$steps4z suffix=-zero-shot
        data=$out/table4/demos60-$demos4z per_task=$demos4z seeds=$seeds4z ep=$episodes4z
        [[ $family == distances-words ]] && recipe+=(--set policy.text_encoder=words) suffix=-zero-shot-words
        [[ $family == distances-object ]] && recipe+=(--set policy.task_name_placeholder=object) \
          suffix=-zero-shot-object
        collect suites/push-sizes.json "$out/table4/push-sizes-$pushes4z" "$pushes4z"
        more_data=(--data "$out/table4/push-sizes-$pushes4z") ;;
    esac
    collect suites/train60.json "$data" "$per_task"
    for n in 10 30 60; do
      train "$data" "$out/table4/policy$n$suffix" "$budget" --tasks-limit "$n"
      $b eval --policy "$out/table4/policy$n$suffix" --zero-shot --tasks suites/table4.json --episodes "$ep" \
        --out "$out/table4/eval$n$suffix"
    done
    if [[ $family == distances* ]]; then
      # Trained tasks in other words, and the same tasks in their own, on the same seeds.
      paraphrases "$out/table4/paraphrases60$suffix" --policy "$out/table4/policy60$suffix"
    fi
    [[ $family == minilm || $family == distances-words ]] && continue
    # The 60-task policy again with each further training seed (seed 0 is policy60).
    for seed in $seeds; do
      [[ $seed == 0 ]] && continue
      train "$data" "$out/table4/policy60$suffix-seed$seed" "$budget" --seed "$seed"
      $b eval --policy "$out/table4/policy60$suffix-seed$seed" --zero-shot --tasks suites/table4.json \
        --episodes "$ep" --out "$out/table4/eval60$suffix-seed$seed"
    done
    seeds_md=$out/table4/seeds60$suffix.md
    {
      echo "| 60-task $family policy, training seed | zero-shot |"
      echo "|---|---:|"
      for seed in $seeds; do
        f=$out/table4/eval60$suffix$([[ $seed == 0 ]] || echo "-seed$seed")/eval.md
        echo "| $seed | $(grep -m1 '^| \*\*average' "$f" | cut -d'|' -f3 | sed 's/[*% ]//g') % |"
      done
    } >"$seeds_md"
    awk -F'|' 'NR > 2 { s += $3; n++ } END { if (n) printf "| mean of %d | %.1f %% |\n", n, s / n }' "$seeds_md" >>"$seeds_md"
    # The same seeds as one seed ensemble: their predicted chunks averaged at every step.
    members=()
    for seed in $seeds; do
      members+=(--policy "$out/table4/policy60$suffix$([[ $seed == 0 ]] || echo "-seed$seed")")
    done
    $b eval "${members[@]}" --zero-shot --tasks suites/table4.json --episodes "$ep" \
      --out "$out/table4/eval60$suffix-ensemble"
    echo "| ensemble of the $((${#members[@]} / 2)) seeds | $(grep -m1 '^| \*\*average' "$out/table4/eval60$suffix-ensemble/eval.md" | cut -d'|' -f3 | sed 's/[*% ]//g') % |" >>"$seeds_md"
    cat "$seeds_md"
    [[ $family == distances || $family == distances-object ]] &&
      paraphrases "$out/table4/paraphrases60$suffix-ensemble" "${members[@]}"
  done
  more_data=()
  $b eval --primitives --tasks suites/table4.json --episodes "$episodes" --out "$out/table4/eval-collection"
  if [[ " ${families[*]} " == *" distances"* && $episodes4z != "$episodes" ]]; then
    $b eval --primitives --tasks suites/table4.json --episodes "$episodes4z" --out "$out/table4/eval-collection-$episodes4z"
  fi
fi

if [[ $which == 5 || $which == all ]]; then
  # Table 5: fine-tuning on four new tasks with 20/50/80/100 demonstrations, from scratch and from
  # the 10-, 30- and 60-task word-bag policies of Table 4 (run Table 4 first for those rows), by
  # two protocols: the paper's (one pass over the demonstrations at batch 256: `paper-…`) and
  # STEPS5 gradient steps at batch 64 (`steps-…`).
  collect suites/table5.json "$out/table5/demos" 100
  recipe=(--recipe recipes/table45.json)
  for pre in 0 10 30 60; do
    init=()
    if [[ $pre != 0 ]]; then
      [[ -d $out/table4/policy$pre ]] || { echo "table 5: no $out/table4/policy$pre; run table 4 first" >&2; continue; }
      init=(--init "$out/table4/policy$pre")
    fi
    for n in 20 50 80 100; do
      $b train --data "$out/table5/demos" --out "$out/table5/paper-pre$pre-n$n" "${recipe[@]}" --epochs 1 --batch 256 \
        --demos-per-task "$n" "${init[@]}"
      train "$out/table5/demos" "$out/table5/steps-pre$pre-n$n" "$steps5" --demos-per-task "$n" "${init[@]}"
      for protocol in paper steps; do
        $b eval --policy "$out/table5/$protocol-pre$pre-n$n" --tasks suites/table5.json --episodes "$episodes" \
          --out "$out/table5/eval-$protocol-pre$pre-n$n"
      done
    done
  done
  # One table per protocol: the average over the four tasks, pre-training by demonstrations.
  for protocol in paper steps; do
    {
      echo "| $protocol: pre-trained on | 20 demos | 50 demos | 80 demos | 100 demos |"
      echo "|---|---:|---:|---:|---:|"
      for pre in 0 10 30 60; do
        row="| $pre tasks |"
        for n in 20 50 80 100; do
          f=$out/table5/eval-$protocol-pre$pre-n$n/eval.md
          cell=$([[ -f $f ]] && grep -m1 '^| \*\*average' "$f" | cut -d'|' -f3 | sed 's/\*//g; s/^ *//; s/ *$//' || echo "—")
          row="$row ${cell:-—} |"
        done
        echo "$row"
      done
    } >"$out/table5/table5-$protocol.md"
    cat "$out/table5/table5-$protocol.md"
  done
fi
echo "tables under $out/: table3/eval/eval.md, table4/eval*/eval.md (-minilm: the sentence encoder; -zero-shot, -zero-shot-words, -zero-shot-object: the zero-shot recipe with the sentence encoder, the word bag, the placeholder; paraphrases60*/: its 60-task policies on train60-paraphrases.json and in own words; seeds60*.md: the 60-task policies by training seed), table5/table5-paper.md and table5-steps.md (each cell: table5/eval-*/eval.md)"
