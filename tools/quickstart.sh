#!/usr/bin/env bash
# The main job on a small default: install what is missing, build, start an
# env server on a free loopback port, fly a few episodes from Python with
# constant gains (printing their returns), then train the default recipe for
# a few episodes through the server and fly the learnt actor on fixed starts.
# TRAIN_EPISODES=1000 gives the full run (about 30-60 s); 0 skips training.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install_deps.sh
bash tools/build.sh

log=$(mktemp)
build/bin/aeropilot-env-server --address 127.0.0.1:0 >"$log" 2>&1 &
server=$!
trap 'kill -TERM $server 2>/dev/null; wait $server 2>/dev/null; rm -f "$log"' EXIT
target=""
for _ in $(seq 100); do
  target=$(sed -n 's/.*listening on \([^ ]*\).*/\1/p' "$log" | head -1)
  [[ -n "$target" ]] && break
  sleep 0.1
done
[[ -n "$target" ]] || { echo "env server did not start:"; cat "$log"; exit 1; }
echo "env server at $target"
.venv/bin/python -m aeropilot.fly --target "$target" \
  --episodes "${EPISODES:-5}" --gains 1.2,0.01,5,-0.25 --seed "${SEED:-1}"

episodes=${TRAIN_EPISODES:-60}
if ((episodes > 0)); then
  out=${OUT_DIR:-runs/quickstart}
  echo "training $episodes episodes of trainer/configs/aeropilot.yaml into $out"
  build/bin/aeropilot-train --config trainer/configs/aeropilot.yaml --target "$target" \
    --episodes "$episodes" --seed "${SEED:-1}" --out "$out"
  build/bin/aeropilot-policy-eval --target "$target" --policy "$out/final_actor.apck" \
    --count 20 --seed 1000000 --out "$out/policy_eval.json"
fi
