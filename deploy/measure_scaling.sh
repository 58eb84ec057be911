#!/usr/bin/env bash
# Training throughput (env steps/s) with 1, 2, ... env-server replicas, through
# the compose stack exactly as deploy/test.sh runs it (same image, trainer
# reaching the replicas by service name). An experiment, not a test: it
# prints a Markdown table for docs/deploy.md and the raw summaries.
#
# Usage: deploy/measure_scaling.sh [REPLICA_COUNTS...]      (default: 1 2 3)
# Env:   TRAIN_CONFIG (aeropilot), TRAIN_EPISODES (160), TRAIN_WORKERS (6),
#        TRAIN_EPISODES_PER_WORKER (4),
#        TRAIN_EXTRA (extra aeropilot-train flags, e.g. "--set agent.warmup_steps=0"),
#        REPEATS (2), OUT (a mktemp dir; summaries kept there).
# Needs a running Docker engine and the aeropilot image (deploy/test.sh builds
# both).
set -euo pipefail
cd "$(dirname "$0")/.."

COUNTS=("$@")
((${#COUNTS[@]})) || COUNTS=(1 2 3)
TRAIN_CONFIG=${TRAIN_CONFIG:-aeropilot}
TRAIN_EPISODES=${TRAIN_EPISODES:-160}
TRAIN_WORKERS=${TRAIN_WORKERS:-6}
TRAIN_EXTRA=${TRAIN_EXTRA:-}
REPEATS=${REPEATS:-2}
OUT=${OUT:-$(mktemp -d /tmp/aeropilot-scaling.XXXXXX)}
mkdir -p "$OUT"
PROJECT=aeropilot-scaling
export AEROPILOT_IMAGE=${AEROPILOT_IMAGE:-aeropilot:latest} EVAL_PORT=0
COMPOSE=(docker-compose --ansi never -f deploy/compose.yaml -p "$PROJECT")

trap 'timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 10 >/dev/null 2>&1 || true' EXIT
docker image inspect "$AEROPILOT_IMAGE" >/dev/null || { echo "no image $AEROPILOT_IMAGE: run deploy/test.sh first" >&2; exit 1; }

echo "config $TRAIN_CONFIG, $TRAIN_EPISODES episodes, $TRAIN_WORKERS Session streams, extra: '${TRAIN_EXTRA}'" >&2
echo "| env-server replicas | run | env steps/s | updates/s | wall s | episodes per replica |"
echo "|---|---|---|---|---|---|"
for n in "${COUNTS[@]}"; do
  for rep in $(seq "$REPEATS"); do
    timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 10 >/dev/null 2>&1 || true
    timeout 180 "${COMPOSE[@]}" up -d --no-build --scale env-server="$n" env-server >/dev/null 2>&1
    timeout 90 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
      aeropilot-env-stats --host env-server --expect "$n" --wait-s 60 >/dev/null
    name="scaling-r$n-$rep"
    # shellcheck disable=SC2086  # TRAIN_EXTRA is a list of flags
    timeout 1800 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
      aeropilot-train --config "/usr/local/share/aeropilot/configs/$TRAIN_CONFIG.yaml" \
      --target dns:///env-server:50051 --workers-per-target "$TRAIN_WORKERS" \
      --episodes-per-worker "${TRAIN_EPISODES_PER_WORKER:-4}" \
      --episodes "$TRAIN_EPISODES" --seed 1 --quiet $TRAIN_EXTRA \
      --out "/var/lib/aeropilot/runs/$name" >"$OUT/$name.log" 2>&1
    timeout 60 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
      cat "/var/lib/aeropilot/runs/$name/summary.json" >"$OUT/$name.summary.json"
    timeout 90 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
      aeropilot-env-stats --host env-server --expect "$n" --wait-s 10 >"$OUT/$name.stats.json"
    /usr/bin/python3 - "$OUT/$name.summary.json" "$OUT/$name.stats.json" "$n" "$rep" <<'EOF'
import json, sys
s, stats = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
per = "/".join(str(x["episodes_created"]) for x in sorted(stats, key=lambda x: -x["episodes_created"]))
print(f"| {sys.argv[3]} | {sys.argv[4]} | {s['env_steps_per_s']:.0f} | {s['updates_per_s']:.0f} | "
      f"{s['wall_s']:.1f} | {per} |")
EOF
  done
done
echo "summaries and logs: $OUT" >&2
