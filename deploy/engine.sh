# Sourced by deploy/test.sh, deploy/swarm_test.sh and deploy/sweep.sh (bash,
# set -euo pipefail): a Docker engine that answers and the aeropilot image
# (Debian's docker.io/docker-compose/debootstrap, dockerd started
# when no engine answers, the base image from deploy/build-base-image.sh, the
# image built through compose, so every script hits one build cache).
#
# The caller defines log() and fail(), runs from the repository root, and
# calls engine_stop_started_dockerd from its EXIT trap.
# Sets ENGINE_STARTED_DOCKERD_PID when it started dockerd.

ENGINE_STARTED_DOCKERD_PID=""
export AEROPILOT_IMAGE=${AEROPILOT_IMAGE:-aeropilot:latest}
# The legacy builder honours the root .dockerignore and needs no buildx plugin.
export DOCKER_BUILDKIT=0 COMPOSE_DOCKER_CLI_BUILD=0

engine_ensure_docker() {
  local missing=()
  command -v docker >/dev/null || missing+=(docker.io)
  command -v dockerd >/dev/null || missing+=(docker.io)
  command -v docker-compose >/dev/null || missing+=(docker-compose)
  command -v debootstrap >/dev/null || missing+=(debootstrap)
  if ((${#missing[@]})); then
    [[ $(id -u) -eq 0 ]] || fail "missing ${missing[*]} (apt-get install them, or run as root)"
    log "installing ${missing[*]}"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}" >/dev/null ||
      { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}" >/dev/null; }
  fi
  if ! docker info >/dev/null 2>&1; then
    [[ $(id -u) -eq 0 ]] || fail "no Docker engine answers and starting dockerd needs root"
    log "starting dockerd (log: /tmp/aeropilot-dockerd.log)"
    dockerd >/tmp/aeropilot-dockerd.log 2>&1 &
    ENGINE_STARTED_DOCKERD_PID=$!
    for _ in $(seq 60); do docker info >/dev/null 2>&1 && break; sleep 1; done
    docker info >/dev/null 2>&1 || fail "dockerd did not come up in 60 s (see /tmp/aeropilot-dockerd.log)"
  fi
  log "engine $(docker info --format '{{.ServerVersion}} storage={{.Driver}} cgroup={{.CgroupVersion}}')"
}

# Builds $AEROPILOT_IMAGE (a cache hit when one of the scripts built this tree
# before). $1: a scratch directory for the build log.
engine_build_image() {
  timeout 1200 deploy/build-base-image.sh || fail "could not build debian:bookworm-slim"
  log "building $AEROPILOT_IMAGE (cached unless the sources changed)"
  timeout 2400 docker-compose --ansi never -f deploy/compose.yaml -p aeropilot-build build env-server \
    >"$1/build.log" 2>&1 || { tail -40 "$1/build.log" >&2; fail "image build failed"; }
  docker image inspect "$AEROPILOT_IMAGE" --format 'image {{.Id}} {{.Size}} bytes' | sed 's/^/    /' >&2
}

engine_stop_started_dockerd() {
  [[ -n $ENGINE_STARTED_DOCKERD_PID ]] || return 0
  log "stopping the dockerd this script started (pid $ENGINE_STARTED_DOCKERD_PID)"
  kill -TERM "$ENGINE_STARTED_DOCKERD_PID" 2>/dev/null
  for _ in $(seq 30); do kill -0 "$ENGINE_STARTED_DOCKERD_PID" 2>/dev/null || break; sleep 1; done
}
