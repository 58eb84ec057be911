#!/bin/bash
# Runs the training experiments of docs/results.md against a local env server
# and evaluates every run on the project's 200 evaluation starts (seeds
# 1000000..1000199, apart from all training seeds).
#   tools/experiments/run_results.sh [BUILD_DIR] [OUT_DIR] [GROUP...]
# GROUP: default paper ablations variants baselines (all when none given).
# DEFAULT_SEEDS / PAPER_SEEDS choose the seeds of those groups (default 1..5),
# ABLATION_SEEDS those of the ablations (default 1), ABLATIONS which ones (default all),
# VARIANT_SEEDS those of the variants (default 1).
# Each run writes OUT_DIR/<name>/seed<S>/ (the trainer's outputs) plus
# eval_final.json and eval_best.json (aeropilot-policy-eval).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}
out=${2:-$root/results}
shift 2 || true
groups=${*:-"baselines default paper ablations variants"}
bin=$build/bin
mkdir -p "$out"

# A private env server on a free port, stopped on exit.
log=$out/env-server.log
"$bin/aeropilot-env-server" --address 127.0.0.1:0 > "$out/env-server.out" 2> "$log" &
server_pid=$!
trap 'kill $server_pid 2>/dev/null; wait $server_pid 2>/dev/null || true' EXIT
for _ in $(seq 50); do
  target=$(grep -o '127.0.0.1:[0-9]*' "$out/env-server.out" || true)
  [ -n "$target" ] && break
  sleep 0.1
done
[ -n "$target" ] || { echo "env server did not start (see $log)"; exit 1; }
echo "env server at $target"

train() {  # name config seed [flags...]
  local name=$1 config=$2 seed=$3; shift 3
  local dir=$out/$name/seed$seed
  rm -rf "$dir"
  mkdir -p "$dir"
  echo "== $name seed $seed: aeropilot-train --config $config --seed $seed $*" | tee "$dir/command.txt"
  "$bin/aeropilot-train" --config "$root/trainer/configs/$config" --target "$target" --out "$dir" \
    --seed "$seed" --quiet "$@" > "$dir/train.log" 2>&1
  tail -1 "$dir/train.log"
  if grep -q '"action_mode": "gains"' "$dir/final_actor.apck" 2>/dev/null || \
     head -c 4000 "$dir/final_actor.apck" | grep -q '"action_mode":"gains"'; then
    "$bin/aeropilot-policy-eval" --target "$target" --policy "$dir/final_actor.apck" --out "$dir/eval_final.json"
    "$bin/aeropilot-policy-eval" --target "$target" --policy "$dir/best_actor.apck" --out "$dir/eval_best.json"
  fi
}

for group in $groups; do
  case $group in
    baselines)
      mkdir -p "$out/baselines"
      "$bin/aeropilot-policy-eval" --target "$target" --gains 1.2,0.01,5,-0.25 --out "$out/baselines/textbook.json"
      # The best single constant-gain vector of docs/baselines.md (aeropilot-gain-fit).
      "$bin/aeropilot-policy-eval" --target "$target" \
        --gains 1.096179020735217,0.009199828271947588,8.840776950745418,-0.2561644015625705 \
        --out "$out/baselines/best_constant.json"
      ;;
    default)
      for s in ${DEFAULT_SEEDS:-1 2 3 4 5}; do train aeropilot aeropilot.yaml $s; done
      ;;
    paper)
      for s in ${PAPER_SEEDS:-1 2 3 4 5}; do train paper paper.yaml $s; done
      ;;
    ablations)  # one lever of the default recipe undone (or, td3, added) at a time
      for s in ${ABLATION_SEEDS:-1}; do
        for abl in ${ABLATIONS:-no_action_repeat policy_critic paper_map td3 paper_noise no_warm_start no_critic_warmup}; do
          case $abl in
            no_action_repeat) flags=(--action-repeat 1 --set noise.dt=0.01) ;;
            policy_critic) flags=(--critic-observation policy) ;;
            paper_map) flags=(--action-map paper) ;;
            td3) flags=(--twin-critics true --target-noise 0.05 --actor-delay 2) ;;  # a lever added
            paper_noise) flags=(--sigma 0.1) ;;
            no_warm_start) flags=(--set network.initial_gains=[] --set network.actor_output_init_scale=1) ;;
            no_critic_warmup) flags=(--critic-warmup-updates 0) ;;
            *) echo "unknown ablation $abl"; exit 2 ;;
          esac
          train abl_$abl aeropilot.yaml $s "${flags[@]}"
        done
      done
      ;;
    variants)  # the paper's comparisons, for the literal recipe and for the default
      for s in ${VARIANT_SEEDS:-1}; do
        train paper_unshaped paper_unshaped.yaml $s
        train paper_no_normalisation paper_no_normalisation.yaml $s
        train paper_fixed_setpoint paper_fixed_setpoint.yaml $s
        train paper_fin_scratch paper_fin_scratch.yaml $s
        train aeropilot_unshaped aeropilot.yaml $s --reward unshaped
        train aeropilot_no_normalisation aeropilot.yaml $s --normalise false
      done
      ;;
    *) echo "unknown group $group"; exit 2 ;;
  esac
done
echo "done: $out"
