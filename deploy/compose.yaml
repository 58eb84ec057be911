# aeropilot on one Docker host (docker-compose 1.29, Debian's) or on a Swarm
# (docker stack deploy -c deploy/compose.yaml aeropilot). See docs/deploy.md.
#
#   docker-compose -f deploy/compose.yaml -p aeropilot build
#   docker-compose -f deploy/compose.yaml -p aeropilot up -d --scale env-server=3 env-server eval-server
#   docker-compose -f deploy/compose.yaml -p aeropilot run --rm trainer
#
# The trainer reaches every env-server replica through the one service name:
# Docker's DNS answers "env-server" with one address per replica and gRPC's
# dns resolver + round_robin policy spreads the trainer's Session streams
# over them. Servers bind 0.0.0.0 inside their containers; nothing is
# published on the host except the eval server, on loopback only. Prometheus
# metrics on port 9464 of each container (deploy/prometheus/ scrapes them).
#
# PLAINTEXT, NO TOKEN (--insecure-public), on purpose: this file is for one
# host's private compose network, which only these containers join, and a
# token without TLS would cross it in clear. Anything that joins the network
# (or reaches the eval port on the host's loopback) can run episodes. For
# anything wider, give the servers TLS and --auth-token-file and the trainer
# --tls-ca and --auth-token-file (docs/deploy.md, "TLS and a token").
version: "3.8"

x-image: &image
  image: ${AEROPILOT_IMAGE:-aeropilot:latest}

services:
  env-server:
    <<: *image
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    command: ["aeropilot-env-server", "--address", "0.0.0.0:50051",
              "--threads", "${ENV_SERVER_THREADS:-1}", "--drain-s", "1",
              "--metrics-address", "0.0.0.0:9464", "--insecure-public"]
    stop_grace_period: 15s
    deploy:
      replicas: 3
      # Swarm: answer the service name with every task's address (DNS round
      # robin) instead of one virtual IP, so gRPC sees each replica.
      endpoint_mode: dnsrr
      restart_policy:
        condition: on-failure

  eval-server:
    <<: *image
    command: ["aeropilot-eval-server", "--address", "0.0.0.0:50051",
              "--baseline-table", "/usr/local/share/aeropilot/baseline_gains.csv",
              "--checkpoint-dir", "/var/lib/aeropilot/runs", "--drain-s", "1",
              "--metrics-address", "0.0.0.0:9464", "--insecure-public"]
    stop_grace_period: 15s
    # Can read trainer checkpoints by path (Policy.checkpoint_path) from the
    # runs volume, read-only; clients may also send the bytes.
    volumes:
      - runs:/var/lib/aeropilot/runs:ro
    ports:
      # Loopback of the Docker host only; EVAL_PORT=0 lets Docker pick a port
      # (docker-compose port eval-server 50051 tells which).
      - "127.0.0.1:${EVAL_PORT:-50052}:50051"
    deploy:
      replicas: 1
      restart_policy:
        condition: on-failure

  # A job: runs once, writes its run directory into the runs volume, exits.
  trainer:
    <<: *image
    command: ["aeropilot-train",
              "--config", "/usr/local/share/aeropilot/configs/${TRAIN_CONFIG:-aeropilot}.yaml",
              "--target", "dns:///env-server:50051",
              "--workers-per-target", "${TRAIN_WORKERS:-6}",
              "--episodes-per-worker", "${TRAIN_EPISODES_PER_WORKER:-16}",
              "--episodes", "${TRAIN_EPISODES:-1000}",
              "--seed", "${TRAIN_SEED:-1}",
              "--out", "/var/lib/aeropilot/runs/${RUN_NAME:-compose}"]
    depends_on:
      - env-server
    volumes:
      - runs:/var/lib/aeropilot/runs
    healthcheck:
      disable: true
    restart: "no"
    deploy:
      replicas: 1
      restart_policy:
        condition: none

volumes:
  runs:
