#!/usr/bin/env bash
# Learner tunings in turn, one trial at a time, pinned to one core; a rerun resumes (README.md here).
#
#   docs/results/tuning/queue.sh CORE ITEM...   # tune each ITEM in turn on core CORE
#   docs/results/tuning/queue.sh save           # copy every tuning's records back here
#
# ITEM is a learner (its declared space, into runs/tune_learners/<learner>) or NAME=LEARNER (the
# space docs/results/tuning/NAME/space.yaml, into runs/tune_learners/NAME). A tuning kept here and
# not yet under runs/ is copied there first. Progress goes to runs/tune_learners/queue<CORE>.log.
set -euo pipefail
cd "$(git -C "$(dirname "$0")" rev-parse --show-toplevel)"
kept=docs/results/tuning
runs=runs/tune_learners
python=${PYTHON:-.venv/bin/python}

if [ "${1:-}" = save ]; then
  for dir in "$runs"/*/; do
    name=$(basename "$dir")
    [ -f "$dir/trial_results.jsonl" ] || continue
    mkdir -p "$kept/$name"
    # whole lines only: a trial finishing as this copies may have written part of its line
    grep -a '}$' "$dir/trial_results.jsonl" > "$kept/$name/trial_results.jsonl"
    # no task done there yet: a tuned.json kept from an earlier search of the folder goes
    if [ -f "$dir/tuned.json" ]; then cp "$dir/tuned.json" "$kept/$name/"; else rm -f "$kept/$name/tuned.json"; fi
    echo "saved $name: $(wc -l < "$dir/trial_results.jsonl") trials"
  done
  exit 0
fi

core=${1:?usage: queue.sh CORE ITEM... | queue.sh save}
shift
# one thread per trial: the core is the trial's
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
export XLA_FLAGS="--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
mkdir -p "$runs"
for item in "$@"; do
  name=${item%%=*}
  policy=${item#*=}
  extra=()
  [ "$name" != "$policy" ] && extra=(--space "$kept/$name/space.yaml")
  if [ ! -f "$runs/$name/trial_results.jsonl" ] && [ -f "$kept/$name/trial_results.jsonl" ]; then
    mkdir -p "$runs/$name"
    cp "$kept/$name"/trial_results.jsonl "$runs/$name/"
    [ -f "$kept/$name/tuned.json" ] && cp "$kept/$name/tuned.json" "$runs/$name/"
  fi
  # a tuning of the same folder started by another queue finishes first
  while pgrep -f -- "--out $runs/$name\$" > /dev/null; do sleep 30; done
  echo "== $(date -u +%FT%TZ) $item" >> "$runs/queue$core.log"
  taskset -c "$core" "$python" -m train.cli tune --policy "$policy" "${extra[@]}" --num-cpus 1 \
    --out "$runs/$name" >> "$runs/queue$core.log" 2>&1 || echo "== $item ended with $?" >> "$runs/queue$core.log"
done
