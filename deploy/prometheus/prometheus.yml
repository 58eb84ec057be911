# Prometheus scraping an aeropilot deployment (docs/operations.md): every
# env-server replica and the eval server, found by DNS service discovery on
# their service names, on the metrics port the servers are started with
# (--metrics-address 0.0.0.0:9464 in deploy/compose.yaml and deploy/k8s).
#
# The names resolve to one address per replica wherever the service is
# published that way: compose (Docker's DNS on the project network), Swarm
# with endpoint_mode: dnsrr (deploy/compose.yaml sets it for env-server), and
# a Kubernetes headless Service (for k8s itself, the pods' prometheus.io
# annotations serve the usual kubernetes_sd_configs instead). deploy/prometheus/
# prometheus.sh runs this Prometheus on a stack's network and queries it.
global:
  scrape_interval: 5s
  evaluation_interval: 5s

rule_files:
  - /etc/prometheus/aeropilot/alerts.yml

scrape_configs:
  - job_name: aeropilot-env
    dns_sd_configs:
      - names: [env-server]
        type: A
        port: 9464
        refresh_interval: 5s
  - job_name: aeropilot-eval
    dns_sd_configs:
      - names: [eval-server]
        type: A
        port: 9464
        refresh_interval: 5s
