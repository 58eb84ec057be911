#!/bin/bash
# Runs the training experiments of docs/results.md against a local env server
# and evaluates every run through a local eval server (EvalService, with
# aeropilot-evaluate) on the project's 200 evaluation starts (env seeds
# 1000000..1000199, apart from all training seeds; the trainer's divergence
# rule: |alpha| > 60 deg, rewards floored at -10, -10 per step not flown).
#   tools/experiments/run_results.sh [BUILD_DIR] [OUT_DIR] [GROUP...]
# GROUP: default paper ablations variants baselines levers distilled certify (all but levers,
# distilled and certify when none given).
# levers: ways toward the per-episode bound, each one change to the default recipe
# (LEVERS picks them, LEVER_SEEDS the seeds, default 1..5); besides the 200 starts each final
# actor is also scored on the 1000 held-out starts (env seeds 2000000.., eval_final_heldout.json).
# distilled: the default group's final actors (DISTILL_FROM, default OUT_DIR/aeropilot, every
# seed<S>/final_actor.apck there) distilled into one actor (tools/experiments/distill_table.py:
# their mean u over the envelope as a pre-training table, fitted with no RL), DISTILL_SEEDS fits
# (default 1) into OUT_DIR/distilled/seed<S>/, each scored like a lever (200 and held-out starts)
# and certified (OUT_DIR/distilled/certification/); DISTILL_CERTIFIED=<certification dir>: only
# the teachers certify.py certified there. The recommended recipe (docs/results.md) is
#   DISTILL_CERTIFIED=OUT_DIR/certification run_results.sh BUILD OUT_DIR default certify distilled
# certify (tools/experiments/certify.py) certifies the baselines and every
# CERTIFY_RUNS/aeropilot/seed<S>/{final,best}_actor.apck (default CERTIFY_RUNS=OUT_DIR, i.e.
# the default group's runs; docs/data/runs for the committed ones) through the eval server:
# margins at 6/8/10 km, +-40 % Monte Carlo, the held-out starts; into OUT_DIR/certification/.
# DEFAULT_SEEDS / PAPER_SEEDS choose the seeds of those groups (default 1..5),
# ABLATION_SEEDS those of the ablations (default 1), ABLATIONS which ones (default all),
# VARIANT_SEEDS those of the variants (default 1).
# Each run writes OUT_DIR/<name>/seed<S>/ (the trainer's outputs) plus
# eval_final.json and eval_best.json (aeropilot-evaluate --episodes).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}
out=${2:-$root/results}
shift 2 || true
groups=${*:-"baselines default paper ablations variants"}
bin=$build/bin
mkdir -p "$out"

# A private env server and eval server on free ports, stopped on exit.
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null; wait "$p" 2>/dev/null || true; done' EXIT
address=""
start_server() {  # program name; sets $address to its HOST:PORT
  "$bin/$1" --address 127.0.0.1:0 > "$out/$2.out" 2> "$out/$2.log" &
  pids+=($!)
  address=""
  for _ in $(seq 50); do
    address=$(grep -aho 'listening on 127.0.0.1:[0-9]*' "$out/$2.out" "$out/$2.log" | head -1 | cut -d' ' -f3 || true)
    [ -n "$address" ] && break
    sleep 0.1
  done
  [ -n "$address" ] || { echo "$1 did not start (see $out/$2.log)"; exit 1; }
}
start_server aeropilot-env-server env-server
target=$address
start_server aeropilot-eval-server eval-server
eval_target=$address
echo "env server at $target, eval server at $eval_target"

evaluate() {  # out.json policy flags... (aeropilot-evaluate's defaults are the project's starts)
  local json=$1; shift
  "$bin/aeropilot-evaluate" --address "$eval_target" --count 200 --seed 1000000 --episodes \
    --timeout-s 600 --out "$json" "$@"
}

train() {  # name config seed [flags...]
  local name=$1 config=$2 seed=$3; shift 3
  local dir=$out/$name/seed$seed
  rm -rf "$dir"
  mkdir -p "$dir"
  echo "== $name seed $seed: aeropilot-train --config $config --seed $seed $*" | tee "$dir/command.txt"
  # --force: the folder already holds command.txt and train.log (the trainer
  # refuses a new run into a non-empty --out otherwise; --force keeps them).
  "$bin/aeropilot-train" --config "$root/trainer/configs/$config" --target "$target" --out "$dir" \
    --force --seed "$seed" --quiet "$@" > "$dir/train.log" 2>&1
  tail -1 "$dir/train.log"
  if grep -q '"action_mode": "gains"' "$dir/final_actor.apck" 2>/dev/null || \
     head -c 4000 "$dir/final_actor.apck" | grep -q '"action_mode":"gains"'; then
    evaluate "$dir/eval_final.json" --checkpoint "$dir/final_actor.apck"
    evaluate "$dir/eval_best.json" --checkpoint "$dir/best_actor.apck"
  fi
}

for group in $groups; do
  case $group in
    baselines)
      mkdir -p "$out/baselines"
      evaluate "$out/baselines/textbook.json" --gains 1.2,0.01,5,-0.25
      # The best single constant-gain vector of docs/baselines.md (aeropilot-gain-fit).
      evaluate "$out/baselines/best_constant.json" \
        --gains 1.096179020735217,0.009199828271947588,8.840776950745418,-0.2561644015625705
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
    levers)  # one change to the default recipe at a time, toward the per-episode bound
      for lever in ${LEVERS:-updates2 episodes2000 batch256 pretrain pretrain_only pretrain_only_steps500 pretrain_only_steps8000 pretrain_mh pretrain_mh_only pretrain_fin_only pretrain_fin_only_steps500 lr_cosine nstep3}; do
        case $lever in
          # The actor fitted to per-episode optimal gains of 200 training-distribution starts
          # (env seeds 3000000..: docs/data/runs/levers/), then the default's RL; pretrain_only
          # stops within the warm-up (16 episodes, no update): the fitted actor alone.
          pretrain) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200.csv) ;;
          # _mh: the table's rows repeated over alpha -20..40 deg (gain_table.py --alpha-grid).
          pretrain_mh) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_mh.csv) ;;
          pretrain_mh_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_mh.csv
                                   --episodes 16) ;;
          pretrain_only_steps500) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200.csv
                                         --set network.pretrain_steps=500 --episodes 16) ;;
          pretrain_only_steps8000) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200.csv
                                          --set network.pretrain_steps=8000 --episodes 16) ;;
          # _fin: rows whose optimum swings the fin beyond 1.2 rad get the best single vector
          # (gain_table.py --fin-limit).
          pretrain_fin_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_fin.csv
                                    --episodes 16) ;;
          pretrain_fin_only_steps500) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_fin.csv
                                             --set network.pretrain_steps=500 --episodes 16) ;;
          # _shrink75: every row moved a quarter of the way back to the best single vector
          # (gain_table.py --shrink 0.75), a table smoother across starts.
          pretrain_shrink75_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_shrink75.csv
                                         --set network.pretrain_steps=500 --episodes 16) ;;
          # A diagnostic, not a recipe: the actor fitted to the per-episode optima of the 200
          # evaluation starts themselves (gain_table.py --in-sample), scored on those starts.
          diag_insample_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_insample_200.csv
                                     --set network.pretrain_steps=500 --episodes 16) ;;
          pretrain_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200.csv
                                --episodes 16) ;;
          # The default recipe's 5 committed final actors distilled into one table: their mean u
          # over 1000 envelope draws (tools/experiments/distill_table.py); distill fits it alone
          # (16 episodes, no update, as pretrain_only), distill_rl then runs the default's RL.
          distill) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/distill_table.csv
                          --episodes 16) ;;
          distill_rl) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/distill_table.csv) ;;
          # Prioritised replay (proportional, docs/trainer.md), the paper's alpha 0.6, beta0 0.4.
          per) flags=(--set agent.prioritised_replay=true) ;;
          # _stable: the table of per-episode optima constrained to episodes the evaluator calls
          # stable (aeropilot-gain-fit --stable-only, docs/baselines.md); _lowlr: then the
          # default's RL with the actor learning rate 10x lower, to refine the fitted actor.
          pretrain_stable_only) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_stable.csv
                                       --episodes 16) ;;
          pretrain_stable_only_steps500) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_stable.csv
                                                --set network.pretrain_steps=500 --episodes 16) ;;
          pretrain_stable_lowlr) flags=(--set network.pretrain_table=$root/docs/data/runs/levers/gain_table_train_200_stable.csv
                                        --actor-lr 1e-5) ;;
          # The same with a flatter prioritisation (per collapsed on seeds 4 and 5 at 0.6).
          per_alpha03) flags=(--set agent.prioritised_replay=true --set agent.priority_alpha=0.3) ;;
          updates2) flags=(--updates-per-step 2) ;;
          episodes2000) flags=(--episodes 2000) ;;
          batch256) flags=(--batch-size 256) ;;
          # Both Adam rates along a half cosine to 0.1 of their value over the run's updates.
          lr_cosine) flags=(--set agent.learning_rate_schedule=cosine --set agent.learning_rate_final_fraction=0.1) ;;
          # 3-decision returns (30 control steps) before the bootstrap.
          nstep3) flags=(--set agent.n_step=3) ;;
          *) echo "unknown lever $lever"; exit 2 ;;
        esac
        for s in ${LEVER_SEEDS:-1 2 3 4 5}; do
          train lever_$lever aeropilot.yaml $s "${flags[@]}"
          dir=$out/lever_$lever/seed$s
          "$bin/aeropilot-evaluate" --address "$eval_target" --count 1000 --seed 2000000 \
            --timeout-s 600 --checkpoint "$dir/final_actor.apck" --out "$dir/eval_final_heldout.json"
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
    distilled)
      teachers=(${DISTILL_FROM:-$out/aeropilot}/seed*/final_actor.apck)
      [ -f "${teachers[0]}" ] || { echo "distilled: no final actors in ${DISTILL_FROM:-$out/aeropilot}"; exit 2; }
      mkdir -p "$out/distilled"
      PYTHONPATH=$root/client/python "${PYTHON:-$root/.venv/bin/python}" "$here/distill_table.py" \
        "$out/distilled/distill_table.csv" "${teachers[@]}" \
        ${DISTILL_CERTIFIED:+--certified "$DISTILL_CERTIFIED"} | tee "$out/distilled/distill_table.txt"
      rm -rf "$out/distilled/certify_runs"
      for s in ${DISTILL_SEEDS:-1}; do
        train distilled aeropilot.yaml $s --set network.pretrain_table=$out/distilled/distill_table.csv --episodes 16
        "$bin/aeropilot-evaluate" --address "$eval_target" --count 1000 --seed 2000000 --timeout-s 600 \
          --checkpoint "$out/distilled/seed$s/final_actor.apck" --out "$out/distilled/seed$s/eval_final_heldout.json"
        # certify.py's layout (RUNS/aeropilot/seed<S>/final_actor.apck): the distilled actor is
        # certified like its teachers, the baseline and constant gains not flown again.
        mkdir -p "$out/distilled/certify_runs/aeropilot/seed$s"
        ln -s "$out/distilled/seed$s/final_actor.apck" "$out/distilled/certify_runs/aeropilot/seed$s/"
      done
      "${PYTHON:-$root/.venv/bin/python}" "$here/certify.py" "$eval_target" "$out/distilled/certify_runs" \
        "$out/distilled/certification" --learnt-only --samples "${CERTIFY_SAMPLES:-1000}" \
        --heldout "${HELDOUT_COUNT:-1000}"
      "${PYTHON:-$root/.venv/bin/python}" "$here/certify_tables.py" "$out/distilled/certification" \
        "distilled default recipe"
      tail -n 1 "$out/distilled/certification/headline.md"
      ;;
    certify)
      "${PYTHON:-/usr/bin/python3}" "$here/certify.py" "$eval_target" "${CERTIFY_RUNS:-$out}" \
        "$out/certification" --samples "${CERTIFY_SAMPLES:-1000}" --heldout "${HELDOUT_COUNT:-1000}"
      ;;
    *) echo "unknown group $group"; exit 2 ;;
  esac
done
echo "done: $out"
