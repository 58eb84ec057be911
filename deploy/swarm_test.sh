#!/usr/bin/env bash
# Deployment test on Docker Swarm (CI, after deploy/test.sh): the real image,
# `docker stack deploy` of deploy/compose.yaml + deploy/stack.yaml on a
# single-node swarm, a training through env-server replicas that are scaled
# and replaced while it runs.
#
#  1. Docker engine and image as deploy/test.sh gets them (deploy/engine.sh;
#     the image build is a cache hit after test.sh).
#  2. Swarm: initialises a single-node swarm only if this node is in none
#     (and leaves it at the end); a node already in a swarm must be a manager
#     and stays in it.
#  3. Deploys the stack (3 env-server replicas, endpoint_mode dnsrr), waits
#     until every replica answers EnvService.Stats with fresh counters.
#  4. Starts a poller container on the stack's network that records every
#     replica's Stats (server_id = the task's container, env_steps) about
#     3 times a second, so replicas that are removed later are still accounted for.
#  5. Starts the trainer service (dns:///env-server:50051, round_robin). It
#     runs with a CPU limit of TRAINER_CPUS while the env servers change,
#     so the operations below happen during the run on any machine; then:
#       - scale 3 -> 5, training goes on;
#       - scale 5 -> 2, streams on removed tasks reconnect, training goes on;
#       - rolling update (`docker service update --force`, parallelism 1,
#         start-first): every task replaced, training goes on;
#     then lifts the limit (docker update) and waits for the run to end.
#  6. Checks: the trainer's task exited 0, summary.json says completed with
#     every requested episode, episodes.csv holds each episode index once,
#     the trainer reconnected, its env steps are those of the completed
#     episodes plus fewer than a whole episode per abandoned one, the
#     replicas stepped no more than the trainer received (plus what was in
#     flight at each reconnect), the replicas made by the rolling update
#     (one or both) served the end of the run. Prints what each replica (task) served.
#  7. Removes the stack, its network and volume, the poller; leaves the swarm
#     if it created it; stops dockerd if it started it (also on failure).
#
# Usage: deploy/swarm_test.sh          (from anywhere; exit 0 = pass)
# Env:   STACK (aeropilot-swarm), TRAIN_EPISODES (1200), TRAIN_WORKERS (6),
#        TRAIN_EPISODES_PER_WORKER (2), TRAIN_CONFIG (aeropilot),
#        TRAINER_CPUS (0.15: the trainer's limit during the operations),
#        SWARM_ADVERTISE_ADDR (127.0.0.1, for a swarm this script creates),
#        AEROPILOT_IMAGE (aeropilot:latest), SKIP_BUILD=1 (use the image as is).
# Hook: a Prometheus scrape of the replicas (branch o14metrics) belongs after
# step 5, against the same attachable network (${STACK}_default).
# One brace group: bash parses it completely before running it.
{
set -euo pipefail
cd "$(dirname "$0")/.."

STACK=${STACK:-aeropilot-swarm}
RUN_NAME=swarm-test
export TRAIN_EPISODES=${TRAIN_EPISODES:-1200}
export TRAIN_WORKERS=${TRAIN_WORKERS:-6}
export TRAIN_EPISODES_PER_WORKER=${TRAIN_EPISODES_PER_WORKER:-2}
export TRAIN_CONFIG=${TRAIN_CONFIG:-aeropilot}
export TRAIN_SEED=1 RUN_NAME
export TRAINER_CPUS=${TRAINER_CPUS:-0.15}
export ENV_REPLICAS=3 EVAL_REPLICAS=0 EVAL_PORT=0
SERVICE=${STACK}_env-server
TRAINER=${STACK}_trainer
NETWORK=${STACK}_default
VOLUME=${STACK}_runs
POLLER=${STACK}-stats-poller

WORK=$(mktemp -d /tmp/aeropilot-swarm-test.XXXXXX)
CREATED_SWARM=0 CREATED_GWBRIDGE=0
STEP="start"
T0=$SECONDS
log() { printf '[deploy/swarm_test %4ds] %s\n' $((SECONDS - T0)) "$*" >&2; }
fail() { log "FAIL ($STEP): $*"; exit 1; }
# shellcheck source=deploy/engine.sh
source deploy/engine.sh

remove_stack() {
  docker rm -f "$POLLER" >/dev/null 2>&1
  docker stack rm "$STACK" >/dev/null 2>&1 || return 0
  # stack rm returns before the tasks' containers and the network are gone.
  for _ in $(seq 60); do
    [[ -z $(docker ps -aq --filter "label=com.docker.stack.namespace=$STACK") ]] &&
      ! docker network inspect "$NETWORK" >/dev/null 2>&1 && break
    sleep 1
  done
  for _ in $(seq 20); do
    docker volume inspect "$VOLUME" >/dev/null 2>&1 || break
    docker volume rm "$VOLUME" >/dev/null 2>&1 || sleep 1
  done
}

teardown() {
  local rc=$?
  set +e
  if docker info >/dev/null 2>&1; then
    if [[ $rc -ne 0 ]]; then
      log "failed with status $rc in step '$STEP'; services, trainer and env-server logs:"
      docker stack ps "$STACK" --no-trunc --format '{{.Name}} {{.CurrentState}} {{.Error}}' >&2 2>/dev/null | tail -30
      docker service logs --raw --tail 30 "$TRAINER" >&2 2>/dev/null
      docker service logs --raw --tail 20 "$SERVICE" >&2 2>/dev/null
    fi
    log "teardown: stack rm $STACK, its network and volume"
    remove_stack
    if ((CREATED_SWARM)); then
      log "teardown: leaving the swarm this script created"
      docker swarm leave --force >/dev/null 2>&1
      ((CREATED_GWBRIDGE)) && docker network rm docker_gwbridge >/dev/null 2>&1
    fi
  fi
  engine_stop_started_dockerd
  rm -rf -- "$WORK"
  if [[ $rc -eq 0 ]]; then log "PASS"; fi
  exit $rc
}
trap teardown EXIT
trap 'exit 130' INT TERM

# ---- 1. Engine and image ---------------------------------------------------------
STEP="docker"
engine_ensure_docker
STEP="image build"
if [[ ${SKIP_BUILD:-0} == 1 ]]; then
  docker image inspect "$AEROPILOT_IMAGE" >/dev/null 2>&1 || fail "SKIP_BUILD=1 but no image $AEROPILOT_IMAGE"
else
  engine_build_image "$WORK"
fi

# ---- 2. Swarm ----------------------------------------------------------------------
STEP="swarm"
state=$(docker info --format '{{.Swarm.LocalNodeState}}')
case $state in
  inactive)
    log "initialising a single-node swarm (left again at the end)"
    # swarm init also makes the docker_gwbridge network; leave removes only ingress.
    docker network inspect docker_gwbridge >/dev/null 2>&1 || CREATED_GWBRIDGE=1
    docker swarm init --advertise-addr "${SWARM_ADVERTISE_ADDR:-127.0.0.1}" >/dev/null ||
      fail "docker swarm init failed"
    CREATED_SWARM=1
    ;;
  active)
    [[ $(docker info --format '{{.Swarm.ControlAvailable}}') == true ]] ||
      fail "this node is a swarm worker: run the test on a manager"
    log "using the swarm this node is in (it stays)"
    ;;
  *) fail "swarm state '$state': wait until it is active or inactive" ;;
esac
# A run killed hard may have left its stack behind (the name is this test's own).
remove_stack

# ---- 3. Stack ------------------------------------------------------------------------
STEP="stack deploy"
log "docker stack deploy: $ENV_REPLICAS env-server replicas (dnsrr), trainer at 0 tasks"
docker stack deploy -c deploy/compose.yaml -c deploy/stack.yaml "$STACK" >"$WORK/deploy.log" 2>&1 ||
  { cat "$WORK/deploy.log" >&2; fail "docker stack deploy failed"; }

# Stats of every replica behind the service name, from inside the network.
stats() {  # expect wait_s
  timeout 120 docker run --rm --network "$NETWORK" "$AEROPILOT_IMAGE" \
    aeropilot-env-stats --host env-server --port 50051 --expect "$1" --wait-s "$2"
}
STEP="stats before"
stats "$ENV_REPLICAS" 90 >"$WORK/stats-before.json" 2>"$WORK/stats-before.err" ||
  fail "replicas do not answer: $(cat "$WORK/stats-before.err")"
/usr/bin/python3 - "$WORK/stats-before.json" "$ENV_REPLICAS" <<'EOF' || fail "replicas not fresh"
import json, sys
stats, n = json.load(open(sys.argv[1])), int(sys.argv[2])
assert len(stats) == n, f"{len(stats)} replicas answer, expected {n}"
assert len({s["server_id"] for s in stats}) == n, f"server_id not distinct: {stats}"
assert not [s for s in stats if s["episodes_created"]], f"replicas served episodes already: {stats}"
print(f"    {n} replicas, fresh: {sorted(s['server_id'] for s in stats)}", file=sys.stderr)
EOF

# ---- 4. Poller -------------------------------------------------------------------------
STEP="poller"
docker run -d --name "$POLLER" --network "$NETWORK" "$AEROPILOT_IMAGE" sh -c \
  'while :; do aeropilot-env-stats --host env-server --wait-s 0 --timeout-ms 1000 2>/dev/null; sleep 0.3; done' \
  >/dev/null || fail "could not start the Stats poller"
# Task names of the replicas (server_id is the task container's short id).
tasks_snapshot() {
  docker ps -a --no-trunc --filter "label=com.docker.swarm.service.name=$SERVICE" \
    --format '{{.ID}} {{.Names}}' >>"$WORK/tasks.txt"
}
tasks_snapshot

# ---- 5. Training while the service changes --------------------------------------------
STEP="trainer start"
log "training: $TRAIN_EPISODES episodes, $TRAIN_WORKERS Session streams -> dns:///env-server:50051 (trainer limited to $TRAINER_CPUS CPU)"
docker service scale --detach "$TRAINER=1" >/dev/null 2>&1 || fail "could not start the trainer service"
trainer_cid=""
for _ in $(seq 60); do
  trainer_cid=$(docker ps -q --filter "label=com.docker.swarm.service.name=$TRAINER")
  [[ -n $trainer_cid ]] && break
  sleep 1
done
[[ -n $trainer_cid ]] || fail "no trainer container after 60 s"

episodes_done() {  # rows of episodes.csv (0 before the file exists)
  local lines
  lines=$(docker exec "$trainer_cid" sh -c "wc -l < /var/lib/aeropilot/runs/$RUN_NAME/episodes.csv" 2>/dev/null) ||
    { echo 0; return; }
  echo $((lines > 0 ? lines - 1 : 0))
}
trainer_running() { [[ $(docker inspect --format '{{.State.Running}}' "$trainer_cid" 2>/dev/null) == true ]]; }
# Waits until the trainer completed more than $1 episodes and is still running.
wait_progress() {
  local from=$1 now
  for _ in $(seq 180); do
    trainer_running || fail "the trainer stopped before the operations ended (at $(episodes_done) episodes; raise TRAIN_EPISODES or lower TRAINER_CPUS)"
    now=$(episodes_done)
    ((now > from)) && { echo "$now"; return; }
    sleep 1
  done
  fail "the trainer made no progress in 180 s (at $from episodes)"
}
done_rows=$(wait_progress 0)
log "    trainer running, $done_rows episodes done"

operate() {  # description, then the command
  local what=$1 before
  shift
  STEP=$what
  before=$(episodes_done)
  log "$what (trainer at $before episodes)"
  "$@" >"$WORK/op.log" 2>&1 || { cat "$WORK/op.log" >&2; fail "$what failed"; }
  tasks_snapshot
  trainer_running || fail "the trainer stopped during '$what'"
  done_rows=$(wait_progress "$(episodes_done)")
  log "    done; training goes on: $done_rows episodes"
}
operate "scale 3 -> 5" docker service scale --detach=false "$SERVICE=5"
operate "scale 5 -> 2" docker service scale --detach=false "$SERVICE=2"
operate "rolling update" docker service update --force --detach=false "$SERVICE"

STEP="training"
log "operations done at $done_rows episodes; lifting the trainer's CPU limit"
docker update --cpus "$(nproc)" "$trainer_cid" >/dev/null || fail "docker update --cpus failed"
for _ in $(seq 900); do trainer_running || break; sleep 1; done
trainer_running && fail "the trainer still runs after 15 minutes"
task=$(docker service ps -q "$TRAINER")
[[ $(wc -w <<<"$task") -eq 1 ]] || fail "expected one trainer task, got: $task"
exit_code=$(docker inspect --format '{{.Status.ContainerStatus.ExitCode}}' "$task")
task_state=$(docker inspect --format '{{.Status.State}} {{.Status.Err}}' "$task")
docker service logs --raw "$TRAINER" >"$WORK/train.log" 2>&1
tail -1 "$WORK/train.log" | sed 's/^/    /' >&2
[[ $exit_code == 0 ]] || fail "trainer exited $exit_code (task: $task_state)"

# ---- 6. Checks -------------------------------------------------------------------------------
STEP="checks"
read_run() {
  timeout 60 docker run --rm -v "$VOLUME:/runs:ro" "$AEROPILOT_IMAGE" cat "/runs/$RUN_NAME/$1"
}
read_run summary.json >"$WORK/summary.json" || fail "no summary.json in $VOLUME"
read_run episodes.csv >"$WORK/episodes.csv" || fail "no episodes.csv in $VOLUME"
stats 2 30 >"$WORK/stats-after.json" 2>"$WORK/stats-after.err" ||
  fail "the 2 replicas do not answer: $(cat "$WORK/stats-after.err")"
docker logs "$POLLER" >"$WORK/polls.json" 2>/dev/null
/usr/bin/python3 - "$WORK" <<'EOF' || fail "the run or the replicas' counters are wrong"
import csv, json, pathlib, sys
work = pathlib.Path(sys.argv[1])
summary = json.loads((work / "summary.json").read_text())
final = json.loads((work / "stats-after.json").read_text())
tasks = {}
for line in (work / "tasks.txt").read_text().split("\n"):
    if line:
        cid, name = line.split()
        tasks[cid[:12]] = name.rsplit(".", 1)[0]  # <service>.<slot>
# The poller's output: one JSON array per poll; the last count of each replica wins.
seen, text, decoder, at = {}, (work / "polls.json").read_text(), json.JSONDecoder(), 0
while True:
    while at < len(text) and text[at].isspace():
        at += 1
    if at >= len(text):
        break
    poll, at = decoder.raw_decode(text, at)
    for s in poll:
        seen[s["server_id"]] = s
for s in final:
    seen[s["server_id"]] = s

print("    what each replica served (last Stats seen; the 2 left at the end are exact):", file=sys.stderr)
for sid, s in sorted(seen.items(), key=lambda kv: tasks.get(kv[0], kv[0])):
    print(f"    {tasks.get(sid, '?'):32} server_id {sid} {s['address']:>15}: {s['env_steps']:7d} env steps, "
          f"{s['episodes_created']:4d} episodes, {s['sessions_opened']:2d} sessions", file=sys.stderr)

rows = list(csv.DictReader(open(work / "episodes.csv", newline="")))
n = summary["episodes_requested"]
print(f"    trainer: {summary['stop_reason']}, {summary['episodes']}/{n} episodes, "
      f"{summary['episodes_abandoned']} abandoned, {summary['reconnects']} reconnects, "
      f"{summary['env_steps']} env steps, {summary['updates']} updates, {summary['wall_s']:.1f} s; "
      f"replicas counted {sum(s['env_steps'] for s in seen.values())} env steps", file=sys.stderr)
assert summary["stop_reason"] == "completed", f"{summary['stop_reason']}: {summary.get('message')}"
assert summary["episodes"] == n, f"{summary['episodes']} episodes completed, {n} requested"
indices = sorted(int(r["episode"]) for r in rows)
assert len(rows) == n, f"episodes.csv has {len(rows)} rows, expected {n}"
assert indices == list(range(indices[0], indices[0] + n)), "episodes.csv: episode indices missing or repeated"
assert summary["reconnects"] >= 1, "no stream reconnected: the operations did not reach the trainer"
# The trainer's env_steps count every step it received: those of the
# completed episodes (episodes.csv) plus those of the abandoned ones, each
# shorter than a whole episode.
longest = max(int(r["steps"]) for r in rows)
abandoned_steps = summary["env_steps"] - sum(int(r["steps"]) for r in rows)
assert 0 <= abandoned_steps <= summary["episodes_abandoned"] * longest, \
    f"{abandoned_steps} env steps outside the completed episodes, {summary['episodes_abandoned']} abandoned"
assert (abandoned_steps > 0) == (summary["episodes_abandoned"] > 0), \
    f"{abandoned_steps} env steps outside the completed episodes, {summary['episodes_abandoned']} abandoned"
# The servers stepped at most what the trainer received plus what was in
# flight when a stream broke (under one episode per slot per reconnect); a
# removed replica's last count seen is at most what it stepped.
served = sum(s["env_steps"] for s in seen.values())
slots = summary["layout"]["episodes_per_worker"]
assert served <= summary["env_steps"] + summary["reconnects"] * slots * longest, \
    f"servers stepped {served}, trainer received {summary['env_steps']} ({summary['reconnects']} reconnects)"
assert len(seen) >= 3 + 2 + 2, f"expected at least 7 distinct replicas over the run, saw {len(seen)}"
# The run ended on the tasks the rolling update made (the old ones are gone).
# Not necessarily on both: gRPC's dns resolver re-resolves at most every 30 s,
# so streams broken in quick succession can all land on the task known first.
assert len(final) == 2 and sum(s["env_steps"] for s in final) > 0, \
    f"the replicas made by the rolling update served nothing: {final}"
EOF

STEP="done"
exit 0
}
