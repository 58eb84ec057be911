# Example alerting rules for an aeropilot fleet (docs/operations.md explains
# each). Checked by `promtool check rules` and unit-tested by
# `promtool test rules alerts_test.yml` (ctest metrics_prometheus_test).
groups:
  - name: aeropilot
    rules:
      - alert: AeropilotServerDown
        expr: up{job=~"aeropilot-.*"} == 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.job }} target {{ $labels.instance }} does not answer /metrics"

      - alert: AeropilotEnvNearEpisodeLimit
        expr: aeropilot_env_live_episodes / aeropilot_env_max_episodes > 0.9
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.instance }} holds over 90 % of its --max-episodes; add replicas"

      - alert: AeropilotLimitRejections
        expr: sum by (job, instance, limit) (rate(aeropilot_limit_rejections_total[5m])) > 0
        for: 5m
        labels:
          severity: warning
        annotations:
          summary: "{{ $labels.instance }} refuses requests at limit {{ $labels.limit }}"

      - alert: AeropilotServerErrors
        expr: >
          sum by (job, instance, method)
            (rate(aeropilot_rpc_requests_total{code=~"INTERNAL|UNKNOWN|DATA_LOSS"}[5m])) > 0
        for: 1m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.instance }} answers {{ $labels.method }} with server errors"

      - alert: AeropilotHighRejectionRatio
        expr: >
          sum by (job, instance, method) (rate(aeropilot_rpc_requests_total{code!="OK"}[5m]))
            / sum by (job, instance, method) (rate(aeropilot_rpc_requests_total[5m])) > 0.05
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "over 5 % of {{ $labels.method }} calls on {{ $labels.instance }} fail"

      - alert: AeropilotStepLatencyHigh
        expr: >
          histogram_quantile(0.99, sum by (job, instance, le)
            (rate(aeropilot_rpc_request_duration_seconds_bucket{method="Step",code="OK"}[5m]))) > 0.05
        for: 10m
        labels:
          severity: warning
        annotations:
          summary: "p99 of unary Step on {{ $labels.instance }} is over 50 ms"

      - alert: AeropilotEnvStalled
        expr: aeropilot_env_live_sessions > 0 and rate(aeropilot_env_steps_total[5m]) == 0
        for: 5m
        labels:
          severity: critical
        annotations:
          summary: "{{ $labels.instance }} has open Session streams but takes no steps"
