#!/usr/bin/env bash
# Deployment test (CI): the real image, the real compose stack, a real
# training spread over several env-server replicas.
#
#  0. Checks deploy/k8s/ offline: the project's rules (check_manifests.py) and
#     Kubernetes' own types (validate.sh: Go, k8s.io/api strict decoding).
#  1. Docker: installs Debian's docker.io/docker-compose/debootstrap if missing
#     (root only), starts dockerd if no engine answers.
#  2. Base image: builds debian:bookworm-slim locally when it is missing
#     (deploy/build-base-image.sh; no registry is needed).
#  3. Builds the aeropilot image (deploy/Dockerfile) through compose.
#  4. Brings up REPLICAS env servers and the eval server, waits until Docker
#     reports every container healthy (grpc.health.v1 HEALTHCHECK), checks
#     each replica's own EnvService.Stats counters start at zero.
#  5. Runs a short training against dns:///env-server:50051 (round_robin).
#  6. Checks from the servers' counters that every replica served episodes,
#     and the trainer's summary that the run completed; a real Prometheus
#     (Debian's, deploy/prometheus/prometheus.sh) scraping every replica's
#     /metrics saw aeropilot_env_steps_total go from 0 before the training to
#     what the replicas' own Stats counted after it (its HTTP query API).
#  7. Evaluates the trained actor with the eval server.
#  8. Tears everything down (also on failure or Ctrl-C) and stops dockerd if
#     this script started it.
#
# Usage: deploy/test.sh            (from anywhere; exit 0 = pass)
# Env:   REPLICAS (3), TRAIN_EPISODES (48), TRAIN_WORKERS (6),
#        TRAIN_EPISODES_PER_WORKER (2), TRAIN_CONFIG (aeropilot), PROJECT
#        (aeropilot-test). The image is kept afterwards: it is the build cache.
# The whole script is one brace group: bash parses it completely before
# running, so editing this file during a run cannot break that run.
{
set -euo pipefail
cd "$(dirname "$0")/.."

REPLICAS=${REPLICAS:-3}
PROJECT=${PROJECT:-aeropilot-test}
RUN_NAME=${RUN_NAME:-deploy-test}
export TRAIN_EPISODES=${TRAIN_EPISODES:-48}
export TRAIN_WORKERS=${TRAIN_WORKERS:-6}
export TRAIN_SEED=${TRAIN_SEED:-1}
export TRAIN_CONFIG=${TRAIN_CONFIG:-aeropilot}
# Few episodes in flight per stream, so every stream (and replica) gets work.
export TRAIN_EPISODES_PER_WORKER=${TRAIN_EPISODES_PER_WORKER:-2}
export RUN_NAME
export EVAL_PORT=${EVAL_PORT:-0}  # 0: Docker picks a free loopback port

WORK=$(mktemp -d /tmp/aeropilot-deploy-test.XXXXXX)
COMPOSE=(docker-compose --ansi never -f deploy/compose.yaml -p "$PROJECT")
PROMETHEUS="$PROJECT-prometheus"
STEP="start"
T0=$SECONDS

log() { printf '[deploy/test %4ds] %s\n' $((SECONDS - T0)) "$*" >&2; }
fail() { log "FAIL ($STEP): $*"; exit 1; }
# The engine and the image (sets AEROPILOT_IMAGE and the legacy builder).
# shellcheck source=deploy/engine.sh
source deploy/engine.sh

teardown() {
  local rc=$?
  set +e
  if [[ $rc -ne 0 ]] && docker info >/dev/null 2>&1; then
    log "failed with status $rc in step '$STEP'; compose run output and last server logs:"
    tail -20 "$WORK/compose-run.log" >&2 2>/dev/null
    "${COMPOSE[@]}" logs --tail 40 >&2 2>/dev/null
  fi
  if docker info >/dev/null 2>&1; then
    deploy/prometheus/prometheus.sh stop "$PROMETHEUS" >/dev/null 2>&1
    log "teardown: compose down"
    timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 20 >/dev/null 2>&1
  fi
  engine_stop_started_dockerd
  rm -rf -- "$WORK"
  if [[ $rc -eq 0 ]]; then log "PASS"; fi
  exit $rc
}
trap teardown EXIT
trap 'exit 130' INT TERM

# ---- 0. Kubernetes manifests (offline: kubectl needs a cluster) ---------------
STEP="k8s manifests"
/usr/bin/python3 deploy/k8s/check_manifests.py deploy/k8s >&2 || fail "deploy/k8s is inconsistent"
bash deploy/k8s/validate.sh >&2 || fail "deploy/k8s does not validate against Kubernetes' types"

# ---- 1. Docker ---------------------------------------------------------------
STEP="docker"
engine_ensure_docker

# A previous run killed hard may have left its stack behind.
timeout 120 "${COMPOSE[@]}" down --volumes --remove-orphans --timeout 5 >/dev/null 2>&1 || true

# ---- 2, 3. Base image and image -------------------------------------------------
STEP="image build"
engine_build_image "$WORK"

# ---- 4. Stack ------------------------------------------------------------------
STEP="stack up"
log "up: $REPLICAS env-server replicas + eval-server"
timeout 180 "${COMPOSE[@]}" up -d --no-build --scale env-server="$REPLICAS" env-server eval-server \
  >"$WORK/up.log" 2>&1 || { cat "$WORK/up.log" >&2; fail "compose up failed"; }

wait_healthy() {
  local deadline=$((SECONDS + $1)) ids status unhealthy
  ids=$("${COMPOSE[@]}" ps -q env-server eval-server)
  [[ $(wc -w <<<"$ids") -eq $((REPLICAS + 1)) ]] ||
    fail "expected $((REPLICAS + 1)) containers, compose lists: $ids"
  while :; do
    unhealthy=0
    for id in $ids; do
      status=$(docker inspect --format '{{.State.Health.Status}}' "$id")
      [[ $status == healthy ]] || unhealthy=$((unhealthy + 1))
      [[ $status == unhealthy ]] && fail "container $id is unhealthy: $(docker inspect --format '{{json .State.Health.Log}}' "$id")"
    done
    ((unhealthy == 0)) && return 0
    ((SECONDS < deadline)) || fail "$unhealthy container(s) not healthy after $1 s"
    sleep 1
  done
}
wait_healthy 90
log "all $((REPLICAS + 1)) containers healthy (grpc.health.v1)"

# Every replica's own counters, read inside the compose network by name.
replica_stats() {
  timeout 90 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
    aeropilot-env-stats --host env-server --port 50051 --expect "$REPLICAS" --wait-s 30 \
    2>>"$WORK/compose-run.log"
}
STEP="stats before"
replica_stats >"$WORK/stats-before.json" || fail "Stats of the replicas: $(cat "$WORK/stats-before.json")"
/usr/bin/python3 - "$WORK/stats-before.json" "$REPLICAS" <<'EOF' || fail "replicas not fresh"
import json, sys
stats, n = json.load(open(sys.argv[1])), int(sys.argv[2])
ids = {s["server_id"] for s in stats}
assert len(stats) == n, f"{len(stats)} replicas answer, expected {n}"
assert len(ids) == n, f"server_id not distinct: {sorted(ids)}"
busy = [s for s in stats if s["episodes_created"] != 0]
assert not busy, f"replicas already served episodes before the training: {busy}"
print(f"    {n} replicas, fresh: {sorted(ids)}", file=sys.stderr)
EOF

# A real Prometheus on the stack's network scrapes every replica (DNS service
# discovery on env-server, deploy/prometheus/prometheus.yml). Fresh replicas:
# it must see all of them up and no step counted before the training.
STEP="prometheus"
deploy/prometheus/prometheus.sh stop "$PROMETHEUS" >/dev/null 2>&1 || true
deploy/prometheus/prometheus.sh start "${PROJECT}_default" "$PROMETHEUS" ||
  fail "Prometheus did not start"
prom_value() {  # EXPR -> sum(EXPR) now, "" while it has no sample
  deploy/prometheus/prometheus.sh query "$PROMETHEUS" "sum($1)" 2>/dev/null |
    sed -n 's/.*=> \([-0-9.e+]*\) @.*/\1/p' | head -n1
}
deadline=$((SECONDS + 60))
until [[ "$(prom_value 'up{job="aeropilot-env"}')" == "$REPLICAS" ]]; do
  ((SECONDS < deadline)) || fail "Prometheus does not see $REPLICAS env-server targets up: $(prom_value 'up{job="aeropilot-env"}')"
  sleep 1
done
before=$(prom_value aeropilot_env_steps_total)
[[ "$before" == 0 ]] || fail "Prometheus counts $before env steps before the training"
log "Prometheus scrapes $REPLICAS replicas, aeropilot_env_steps_total 0"

# ---- 5. Training ---------------------------------------------------------------
STEP="training"
log "training: $TRAIN_EPISODES episodes, $TRAIN_WORKERS Session streams -> dns:///env-server:50051"
timeout 600 "${COMPOSE[@]}" run --rm --no-deps -T trainer >"$WORK/train.log" 2>&1 ||
  { tail -30 "$WORK/train.log" >&2; fail "aeropilot-train failed"; }
tail -2 "$WORK/train.log" | sed 's/^/    /' >&2

# ---- 6. Every replica served ---------------------------------------------------
STEP="stats after"
replica_stats >"$WORK/stats-after.json" || fail "Stats of the replicas: $(cat "$WORK/stats-after.json")"
timeout 60 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
  cat "/var/lib/aeropilot/runs/$RUN_NAME/summary.json" >"$WORK/summary.json" 2>>"$WORK/compose-run.log" ||
  fail "no summary.json in the runs volume"
/usr/bin/python3 - "$WORK/stats-after.json" "$WORK/summary.json" "$REPLICAS" <<'EOF' || fail "load was not spread"
import json, sys
stats, summary, n = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), int(sys.argv[3])
assert len(stats) == n, f"{len(stats)} replicas answer, expected {n}"
for s in stats:
    print(f"    {s['server_id']} ({s['address']}): {s['episodes_created']} episodes created, "
          f"{s['env_steps']} env steps, {s['sessions_opened']} sessions", file=sys.stderr)
idle = [s["server_id"] for s in stats if s["episodes_created"] == 0 or s["env_steps"] == 0]
assert not idle, f"replicas that served no episodes: {idle}"
assert summary["stop_reason"] == "completed", f"trainer stopped: {summary['stop_reason']}: {summary.get('message')}"
assert summary["episodes"] >= summary["episodes_requested"], summary
served = sum(s["env_steps"] for s in stats)
assert served >= summary["env_steps"], f"servers counted {served} steps, trainer {summary['env_steps']}"
print(f"    trainer: {summary['episodes']} episodes, {summary['env_steps']} env steps, "
      f"{summary['env_steps_per_s']:.0f} steps/s, best return {summary['best_return']}", file=sys.stderr)
EOF

STEP="prometheus after"
served=$(/usr/bin/python3 -c 'import json,sys; print(sum(s["env_steps"] for s in json.load(open(sys.argv[1]))))' "$WORK/stats-after.json")
deadline=$((SECONDS + 60))
until [[ "$(prom_value aeropilot_env_steps_total)" == "$served" ]]; do
  ((SECONDS < deadline)) || fail "Prometheus counts $(prom_value aeropilot_env_steps_total) env steps, the replicas' Stats $served"
  sleep 1
done
calls=$(prom_value 'aeropilot_rpc_requests_total{job="aeropilot-env"}')
log "Prometheus: aeropilot_env_steps_total 0 -> $served (= the replicas' Stats); $calls env calls counted"

# ---- 7. Evaluation -------------------------------------------------------------
STEP="evaluation"
# The trained actor, read from the runs volume and sent as bytes to the eval
# server by its service name; the shipped baseline on the same starts as a
# check that the server's numbers are sane (SPEC: median about -27, most
# starts stable).
timeout 120 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
  aeropilot-evaluate --address eval-server:50051 --count 20 --seed 1000000 --timeout-s 100 \
  --checkpoint "/var/lib/aeropilot/runs/$RUN_NAME/best_actor.apck" >"$WORK/eval-trained.json" \
  2>>"$WORK/compose-run.log" ||
  fail "evaluating the trained actor: $(cat "$WORK/eval-trained.json")"
timeout 120 "${COMPOSE[@]}" run --rm --no-deps -T trainer \
  aeropilot-evaluate --address eval-server:50051 --count 20 --seed 1000000 --timeout-s 100 \
  --baseline --min-fraction-stable 0.8 >"$WORK/eval-baseline.json" 2>>"$WORK/compose-run.log" ||
  fail "evaluating the baseline: $(cat "$WORK/eval-baseline.json")"
/usr/bin/python3 - "$WORK/eval-trained.json" "$WORK/eval-baseline.json" <<'EOF' || fail "evaluation results"
import json, sys
trained, baseline = (json.load(open(p)) for p in sys.argv[1:3])
for name, r in (("trained actor", trained), ("baseline", baseline)):
    assert r["episodes"] == 20, r
    print(f"    {name}: {r['episodes']} starts, {100 * r['fraction_stable']:.0f} % stable, "
          f"median return {r['median_return']}", file=sys.stderr)
assert baseline["median_return"] is not None and baseline["median_return"] > -100, baseline
EOF

STEP="done"
exit 0
}
