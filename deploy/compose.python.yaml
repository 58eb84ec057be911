# Publishes the env server on the Docker host's loopback for a Python client
# there (docs/python.md): an override of compose.yaml, so that the default
# deployment publishes nothing of the env server.
#
#   docker-compose -f deploy/compose.yaml -f deploy/compose.python.yaml -p aeropilot \
#       up -d --scale env-server=1 env-server
#   .venv/bin/python -c 'import aeropilot; print(aeropilot.get_spec("127.0.0.1:50051"))'
#
# ENV_PORT sets the host port (default 50051). One fixed host port serves one
# replica: with --scale env-server=N>1, set ENV_PORT=0 and Docker gives each
# replica its own port (docker-compose -p aeropilot port --index=K env-server 50051).
# For docker-compose only: Swarm's dnsrr endpoint mode publishes no ingress ports.
version: "3.8"

services:
  env-server:
    ports:
      - "127.0.0.1:${ENV_PORT:-50051}:50051"
