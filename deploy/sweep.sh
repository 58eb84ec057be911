#!/usr/bin/env bash
# A sweep (configs x seeds) as parallel trainer containers against one shared
# env-server fleet on the compose stack (deploy/compose.yaml), every run
# evaluated by the stack's eval server, the outputs collected on the host in
# the layout of tools/experiments/run_results.sh:
#
#   OUT/<config>/seed<S>/   the trainer's run directory (episodes.csv,
#                           summary.json, *_actor.apck, ...), command.txt,
#                           train.log, eval_final.json, eval_best.json
#   OUT/sweep.json          per-run and total throughput, exit codes
#
# so `tools/experiments/plot_results.py OUT FIGURES` reads it as it reads
# run_results.sh's folder. Prints a Markdown table: per trainer env steps/s
# and updates/s (its summary.json) and the total over the sweep's wall time.
#
# Usage: deploy/sweep.sh [--configs "aeropilot paper"] [--seeds "1 2 3 4 5"]
#                        [--replicas 3] [--parallel N] [--episodes N]
#                        [--eval-count 200] [--out DIR] [-- TRAINER_FLAGS...]
#   --configs    names of trainer/configs/*.yaml (default: aeropilot)
#   --seeds      (default: 1 2 3 4 5)
#   --replicas   env-server replicas the trainers share (default 3)
#   --parallel   trainers running at once (default: every run at once)
#   --episodes   override each config's episode count (default: the config's)
#   --eval-count evaluation starts per actor, env seeds 1000000.. (default 200,
#                the project's evaluation; 0: no evaluation)
#   --out        results folder on the host (default ./sweep-results)
#   after --      extra aeropilot-train flags for every run
# Env: AEROPILOT_IMAGE (aeropilot:latest), SKIP_BUILD=1 (use the image as is),
#      PROJECT (aeropilot-sweep), TRAIN_WORKERS (6), TRAIN_EPISODES_PER_WORKER
#      (16, the recipe's; fewer than replicas x workers / trainers spread worse).
# Not a CI test (minutes of training); docs/scaling.md has the measured run.
{
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

CONFIGS="aeropilot" SEEDS="1 2 3 4 5" REPLICAS=3 PARALLEL=0 EPISODES="" EVAL_COUNT=200
OUT=$ROOT/sweep-results
EXTRA=()
while (($#)); do
  case $1 in
    --configs) CONFIGS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --replicas) REPLICAS=$2; shift 2 ;;
    --parallel) PARALLEL=$2; shift 2 ;;
    --episodes) EPISODES=$2; shift 2 ;;
    --eval-count) EVAL_COUNT=$2; shift 2 ;;
    --out) OUT=$2; shift 2 ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) sed -n '2,/^{/p' "$0" | sed '$d'; exit 0 ;;
    *) echo "sweep: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
for c in $CONFIGS; do
  [[ -f trainer/configs/$c.yaml ]] || { echo "sweep: --configs: no trainer/configs/$c.yaml" >&2; exit 2; }
done
[[ $REPLICAS =~ ^[1-9][0-9]*$ ]] || { echo "sweep: --replicas must be a positive integer" >&2; exit 2; }
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

PROJECT=${PROJECT:-aeropilot-sweep}
export EVAL_PORT=0
COMPOSE=(docker-compose --ansi never -f deploy/compose.yaml -p "$PROJECT")
WORK=$(mktemp -d /tmp/aeropilot-sweep.XXXXXX)
T0=$SECONDS
log() { printf '[deploy/sweep %4ds] %s\n' $((SECONDS - T0)) "$*" >&2; }
fail() { log "FAIL: $*"; exit 1; }
# shellcheck source=deploy/engine.sh
source deploy/engine.sh

teardown() {
  local rc=$?
  set +e
  local pids
  pids=$(jobs -pr)
  [[ -n $pids ]] && kill $pids 2>/dev/null
  if docker info >/dev/null 2>&1; then
    docker ps -aq --filter "label=aeropilot.sweep=$PROJECT" | xargs -r docker rm -f >/dev/null 2>&1
    timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 20 >/dev/null 2>&1
  fi
  engine_stop_started_dockerd
  rm -rf -- "$WORK"
  exit $rc
}
trap teardown EXIT
trap 'exit 130' INT TERM

engine_ensure_docker
if [[ ${SKIP_BUILD:-0} == 1 ]]; then
  docker image inspect "$AEROPILOT_IMAGE" >/dev/null 2>&1 || fail "SKIP_BUILD=1 but no image $AEROPILOT_IMAGE"
else
  engine_build_image "$WORK"
fi

log "fleet: $REPLICAS env-server replicas + eval-server ($PROJECT)"
timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 5 >/dev/null 2>&1 || true
timeout 180 "${COMPOSE[@]}" up -d --no-build --scale env-server="$REPLICAS" env-server eval-server \
  >"$WORK/up.log" 2>&1 || { cat "$WORK/up.log" >&2; fail "compose up failed"; }
# A job container of the stack: the image, its network, the host's results
# folder at /sweep, owned by the caller.
job() {  # name, then the command
  local name=$1
  shift
  "${COMPOSE[@]}" run --rm --no-deps -T --name "$PROJECT-$name" --label "aeropilot.sweep=$PROJECT" \
    --user "$(id -u):$(id -g)" -v "$OUT:/sweep" trainer "$@"
}
job fleet-check aeropilot-env-stats --host env-server --expect "$REPLICAS" --wait-s 90 >"$WORK/stats.json" 2>"$WORK/stats.err" ||
  fail "the env servers do not answer"

runs=()
for c in $CONFIGS; do for s in $SEEDS; do runs+=("$c/seed$s"); done; done
((PARALLEL > 0)) || PARALLEL=${#runs[@]}
log "${#runs[@]} runs ($CONFIGS x seeds $SEEDS), $PARALLEL at once, sharing $REPLICAS replicas -> $OUT"

train() {  # config seed: one trainer container; its exit code in exit_code
  local config=$1 seed=$2 dir=$OUT/$1/seed$2 started
  rm -rf -- "$dir"
  mkdir -p "$dir"
  local cmd=(aeropilot-train --config "/usr/local/share/aeropilot/configs/$config.yaml"
             --target dns:///env-server:50051 --workers-per-target "${TRAIN_WORKERS:-6}"
             --episodes-per-worker "${TRAIN_EPISODES_PER_WORKER:-16}" --seed "$seed"
             ${EPISODES:+--episodes "$EPISODES"} --out "/sweep/$config/seed$seed" --force --quiet
             "${EXTRA[@]}")
  echo "== $config seed $seed: ${cmd[*]}" >"$dir/command.txt"
  started=$(date +%s.%N)
  set +e
  job "$config-seed$seed" "${cmd[@]}" >"$dir/train.log" 2>&1
  echo $? >"$WORK/$config-seed$seed.rc"
  set -e
  echo "$started $(date +%s.%N)" >"$WORK/$config-seed$seed.times"
}

sweep_started=$(date +%s.%N)
for run in "${runs[@]}"; do
  while (($(jobs -pr | wc -l) >= PARALLEL)); do sleep 1; done
  config=${run%/*} seed=${run#*/seed}
  log "start $config seed $seed"
  train "$config" "$seed" &
done
wait
sweep_ended=$(date +%s.%N)
log "all trainers ended"

if ((EVAL_COUNT > 0)); then
  for run in "${runs[@]}"; do
    config=${run%/*} seed=${run#*/seed}
    [[ $(cat "$WORK/$config-seed$seed.rc") == 0 ]] || continue
    # Gains actors only, as run_results.sh (the eval server flies gain policies).
    head -c 4000 "$OUT/$run/final_actor.apck" | grep -q '"action_mode": *"gains"' || continue
    for which in final best; do
      job "eval-$config-seed$seed" aeropilot-evaluate --address eval-server:50051 --count "$EVAL_COUNT" \
        --seed 1000000 --episodes --timeout-s 600 --checkpoint "/sweep/$run/${which}_actor.apck" \
        --out "/sweep/$run/eval_$which.json" >>"$WORK/eval.log" 2>&1 ||
        { tail -5 "$WORK/eval.log" >&2; fail "evaluating $run ($which)"; }
    done
  done
  log "evaluated every actor on $EVAL_COUNT starts"
fi

/usr/bin/python3 - "$OUT" "$WORK" "$sweep_started" "$sweep_ended" "$REPLICAS" "${runs[@]}" <<'EOF'
import json, pathlib, sys
out, work = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
t0, t1, replicas, runs = float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]), sys.argv[6:]
wall = t1 - t0
rows, total_steps, total_updates, failed = [], 0, 0, []
print(f"| run | exit | episodes | env steps/s | updates/s | wall s | eval median return (final) |")
print("|---|---|---|---|---|---|---|")
for run in runs:
    key = run.replace("/seed", "-seed")
    rc = int((work / f"{key}.rc").read_text())
    summary_path = out / run / "summary.json"
    s = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    ev_path = out / run / "eval_final.json"
    ev = json.loads(ev_path.read_text()) if ev_path.is_file() else {}
    if rc != 0 or s.get("stop_reason") != "completed":
        failed.append(run)
    total_steps += s.get("env_steps", 0)
    total_updates += s.get("updates", 0)
    row = {"run": run, "exit_code": rc, "stop_reason": s.get("stop_reason"), "episodes": s.get("episodes"),
           "env_steps": s.get("env_steps"), "updates": s.get("updates"), "wall_s": s.get("wall_s"),
           "env_steps_per_s": s.get("env_steps_per_s"), "updates_per_s": s.get("updates_per_s"),
           "eval_final_median_return": ev.get("median_return")}
    rows.append(row)
    fmt = lambda v, f: format(v, f) if isinstance(v, (int, float)) else "-"
    print(f"| {run} | {rc} | {s.get('episodes', '-')} | {fmt(s.get('env_steps_per_s'), '.0f')} | "
          f"{fmt(s.get('updates_per_s'), '.0f')} | {fmt(s.get('wall_s'), '.1f')} | "
          f"{fmt(ev.get('median_return'), '.2f')} |")
total = {"runs": len(runs), "replicas": replicas, "wall_s": wall,
         "env_steps": total_steps, "updates": total_updates,
         "env_steps_per_s": total_steps / wall, "updates_per_s": total_updates / wall}
print(f"| **total** ({len(runs)} trainers, {replicas} replicas) | | | **{total['env_steps_per_s']:.0f}** | "
      f"**{total['updates_per_s']:.0f}** | {wall:.1f} | |")
(out / "sweep.json").write_text(json.dumps({"total": total, "runs": rows}, indent=1) + "\n")
print(f"totals over the sweep's wall time (first start to last end); per run: its summary.json "
      f"(updates/s over its time in updates). Results: {out}", file=sys.stderr)
if failed:
    print(f"runs that did not complete: {failed}", file=sys.stderr)
    sys.exit(1)
EOF
}
