# Docker Swarm additions to deploy/compose.yaml. The stack is the two files
# merged (services, commands, volumes and the dnsrr endpoint come from
# compose.yaml; this file only adds what Swarm needs):
#
#   docker stack deploy -c deploy/compose.yaml -c deploy/stack.yaml aeropilot
#   docker service scale aeropilot_env-server=5
#   docker service update --force aeropilot_env-server        # rolling restart, one task at a time
#   TRAIN_EPISODES=1000 RUN_NAME=run1 docker stack deploy -c deploy/compose.yaml -c deploy/stack.yaml aeropilot
#   docker service scale aeropilot_trainer=1                   # the training job starts now
#
# `docker stack deploy` ignores `build`, `depends_on` and `restart` of
# compose.yaml (it says so); the image must exist on every node (one node
# here: built locally, no registry). deploy/swarm_test.sh is the test of this
# file; docs/deploy.md, "Docker Swarm".
version: "3.8"

services:
  env-server:
    deploy:
      replicas: ${ENV_REPLICAS:-3}
      # Rolling updates one task at a time; the new task must be healthy
      # (grpc.health.v1 HEALTHCHECK of the image) before the old one stops,
      # so the service never drops below its replica count. The trainer's
      # streams on a stopped task reconnect (round_robin re-resolves the
      # service name) and rerun their abandoned episodes as fresh ones.
      update_config:
        parallelism: 1
        order: start-first
        delay: 1s
        monitor: 5s
        failure_action: rollback
      rollback_config:
        parallelism: 1
        order: start-first

  eval-server:
    deploy:
      replicas: ${EVAL_REPLICAS:-1}

  # The training job: 0 tasks at deploy time, so it does not start before the
  # env servers answer; `docker service scale <stack>_trainer=1` starts it once
  # (restart_policy none from compose.yaml: a finished task stays Complete
  # and its exit code is the task's ContainerStatus.ExitCode).
  trainer:
    deploy:
      replicas: 0
      resources:
        limits:
          cpus: "${TRAINER_CPUS:-2}"

networks:
  # Attachable: `docker run --network <stack>_default` reaches the services by
  # name (aeropilot-env-stats, aeropilot-evaluate, a trainer started by hand).
  default:
    driver: overlay
    attachable: true
