#!/usr/bin/env bash
# A Prometheus on a running aeropilot stack's network, scraping its replicas
# with deploy/prometheus/prometheus.yml (DNS service discovery on the service
# names), for deployment tests and for a look by hand. It is Debian's
# prometheus and promtool from this host (tools/install_deps.sh --test),
# bind-mounted into the aeropilot image (glibc, no other library needed), so
# nothing is pulled from a registry.
#
#   prometheus.sh start NETWORK [NAME]   run it on NETWORK (compose: PROJECT_default;
#                                        Swarm: STACK_default, as a service there)
#   prometheus.sh query NAME EXPR        print the instant vector of EXPR (promtool)
#   prometheus.sh wait-rise NAME EXPR [SECONDS]
#                                        wait until sum(EXPR) rises above its first
#                                        non-empty value; exit 1 after SECONDS (60)
#   prometheus.sh stop NAME              remove it
#
# NAME defaults to aeropilot-prometheus. Env: AEROPILOT_IMAGE (aeropilot:latest).
# A deployment test calls, while its trainer runs:
#   deploy/prometheus/prometheus.sh start "${PROJECT}_default"
#   deploy/prometheus/prometheus.sh wait-rise aeropilot-prometheus aeropilot_env_steps_total 90
#   deploy/prometheus/prometheus.sh query aeropilot-prometheus 'up{job="aeropilot-env"}'
#   deploy/prometheus/prometheus.sh stop aeropilot-prometheus   (also in its teardown)
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
IMAGE=${AEROPILOT_IMAGE:-aeropilot:latest}
PROMETHEUS_BIN=${PROMETHEUS_BIN:-$(command -v prometheus || echo /usr/bin/prometheus)}
PROMTOOL_BIN=${PROMTOOL_BIN:-$(command -v promtool || echo /usr/bin/promtool)}

die() { echo "prometheus.sh: $*" >&2; exit 1; }

# The container of NAME: itself (docker run) or its Swarm task's.
container_of() {
  local name=$1
  if docker container inspect "$name" >/dev/null 2>&1; then
    echo "$name"
  else
    docker ps -q -f "label=com.docker.swarm.service.name=$name" | head -n1
  fi
}

start() {
  local network=$1 name=${2:-aeropilot-prometheus}
  [[ -x $PROMETHEUS_BIN && -x $PROMTOOL_BIN ]] ||
    die "no prometheus/promtool on this host (apt-get install prometheus)"
  local scope attachable
  read -r scope attachable < <(docker network inspect -f '{{.Scope}} {{.Attachable}}' "$network") ||
    die "no network $network"
  local args=(--config.file=/etc/prometheus/aeropilot/prometheus.yml
              --storage.tsdb.path=/tmp/prometheus --web.listen-address=127.0.0.1:9090
              --log.level=warn)
  if [[ $scope == swarm && $attachable != true ]]; then
    # A stack's overlay network takes services, not plain containers.
    docker service create --quiet --detach --name "$name" --network "$network" \
      --restart-condition none --user aeropilot \
      --mount "type=bind,src=$PROMETHEUS_BIN,dst=/usr/local/bin/prometheus,readonly" \
      --mount "type=bind,src=$PROMTOOL_BIN,dst=/usr/local/bin/promtool,readonly" \
      --mount "type=bind,src=$HERE,dst=/etc/prometheus/aeropilot,readonly" \
      --no-healthcheck --entrypoint /usr/local/bin/prometheus "$IMAGE" "${args[@]}" >/dev/null
  else
    docker run -d --name "$name" --network "$network" \
      -v "$PROMETHEUS_BIN:/usr/local/bin/prometheus:ro" \
      -v "$PROMTOOL_BIN:/usr/local/bin/promtool:ro" \
      -v "$HERE:/etc/prometheus/aeropilot:ro" \
      --no-healthcheck --entrypoint /usr/local/bin/prometheus "$IMAGE" "${args[@]}" >/dev/null
  fi
  # Ready when its query API answers (promtool inside its container).
  for _ in $(seq 60); do
    if query "$name" 'vector(1)' >/dev/null 2>&1; then return 0; fi
    sleep 1
  done
  die "$name did not become ready"
}

query() {
  local name=$1 expr=$2 container
  container=$(container_of "$name")
  [[ -n $container ]] || die "no running $name"
  docker exec "$container" /usr/local/bin/promtool query instant http://127.0.0.1:9090 "$expr"
}

# The number sum(EXPR) has now, or "" while it has no sample.
value_of() {
  query "$1" "sum($2)" 2>/dev/null | sed -n 's/.*=> \([-0-9.e+]*\) @.*/\1/p' | head -n1
}

wait_rise() {
  local name=$1 expr=$2 seconds=${3:-60} first="" now=""
  local deadline=$((SECONDS + seconds))
  while ((SECONDS < deadline)); do
    now=$(value_of "$name" "$expr")
    if [[ -n $now ]]; then
      if [[ -z $first ]]; then
        first=$now
      elif awk -v a="$now" -v b="$first" 'BEGIN { exit !(a > b) }'; then
        echo "sum($expr): $first -> $now"
        return 0
      fi
    fi
    sleep 2
  done
  die "sum($expr) did not rise within ${seconds}s (first '${first}', last '${now}')"
}

stop() {
  local name=${1:-aeropilot-prometheus}
  docker service rm "$name" >/dev/null 2>&1 || true
  docker rm -f "$name" >/dev/null 2>&1 || true
}

case ${1:-} in
  start) shift; start "$@" ;;
  query) shift; query "$@" ;;
  wait-rise) shift; wait_rise "$@" ;;
  stop) shift; stop "$@" ;;
  *) sed -n '2,24p' "$0" >&2; exit 2 ;;
esac
