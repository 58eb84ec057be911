#!/usr/bin/env bash
# The main job on a small default: install what is missing, build, start an
# env server on a free loopback port, fly a few episodes from Python with
# constant gains (printing their returns), then train the default recipe for
# a few episodes through the server and evaluate the learnt actor on the
# project's first 20 evaluation starts through an eval server (EvalService).
# TRAIN_EPISODES=1000 gives the full run (about 30-60 s); 0 skips training.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh
bash tools/build.sh

pids=() logs=()
trap 'for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null; wait "$p" 2>/dev/null; done; rm -f "${logs[@]}"' EXIT
address=""
start_server() {  # program; sets $address to the HOST:PORT it announces
  local log
  log=$(mktemp)
  logs+=("$log")
  "build/bin/$1" --address 127.0.0.1:0 >"$log" 2>&1 &
  pids+=($!)
  address=""
  for _ in $(seq 100); do
    address=$(sed -n 's/.*listening on \([0-9.]*:[0-9]*\).*/\1/p' "$log" | head -1)
    [[ -n "$address" ]] && break
    sleep 0.1
  done
  [[ -n "$address" ]] || { echo "$1 did not start:"; cat "$log"; exit 1; }
}
start_server aeropilot-env-server
target=$address
echo "env server at $target"
.venv/bin/python -m aeropilot.fly --target "$target" \
  --episodes "${EPISODES:-5}" --gains 1.2,0.01,5,-0.25 --seed "${SEED:-1}"

episodes=${TRAIN_EPISODES:-60}
if ((episodes > 0)); then
  out=${OUT_DIR:-runs/quickstart}
  echo "training $episodes episodes of trainer/configs/aeropilot.yaml into $out"
  build/bin/aeropilot-train --config trainer/configs/aeropilot.yaml --target "$target" \
    --episodes "$episodes" --seed "${SEED:-1}" --out "$out" --force  # quick start's own folder: rerunnable
  start_server aeropilot-eval-server
  echo "eval server at $address"
  build/bin/aeropilot-evaluate --address "$address" --checkpoint "$out/final_actor.apck" \
    --count 20 --seed 1000000 --episodes --out "$out/eval.json"
fi
