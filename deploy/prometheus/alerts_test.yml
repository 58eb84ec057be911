# Unit tests of alerts.yml: `promtool test rules alerts_test.yml` (run from
# this folder by ctest metrics_prometheus_test). Each alert fires on the
# series it is for, and a healthy replica raises none.
rule_files:
  - alerts.yml
evaluation_interval: 1m
tests:
  - interval: 1m
    input_series:
      - series: 'up{job="aeropilot-env",instance="a:9464"}'
        values: '1 0 0 0'
      - series: 'up{job="aeropilot-env",instance="b:9464"}'
        values: '1 1 1 1'
    alert_rule_test:
      - eval_time: 3m
        alertname: AeropilotServerDown
        exp_alerts:
          - exp_labels: {severity: critical, job: aeropilot-env, instance: "a:9464"}
            exp_annotations:
              summary: "aeropilot-env target a:9464 does not answer /metrics"

  - interval: 1m
    input_series:
      - series: 'aeropilot_limit_rejections_total{job="aeropilot-env",instance="a:9464",limit="episodes"}'
        values: '0+3x15'
      - series: 'aeropilot_limit_rejections_total{job="aeropilot-env",instance="b:9464",limit="episodes"}'
        values: '2x15'
    alert_rule_test:
      - eval_time: 12m
        alertname: AeropilotLimitRejections
        exp_alerts:
          - exp_labels: {severity: warning, job: aeropilot-env, instance: "a:9464", limit: episodes}
            exp_annotations:
              summary: "a:9464 refuses requests at limit episodes"

  - interval: 1m
    input_series:
      - series: 'aeropilot_env_live_episodes{job="aeropilot-env",instance="a:9464"}'
        values: '15000x10'
      - series: 'aeropilot_env_max_episodes{job="aeropilot-env",instance="a:9464"}'
        values: '16384x10'
      - series: 'aeropilot_env_live_sessions{job="aeropilot-env",instance="a:9464"}'
        values: '3x10'
      - series: 'aeropilot_env_steps_total{job="aeropilot-env",instance="a:9464"}'
        values: '100x10'
      - series: 'aeropilot_env_live_episodes{job="aeropilot-env",instance="b:9464"}'
        values: '100x10'
      - series: 'aeropilot_env_max_episodes{job="aeropilot-env",instance="b:9464"}'
        values: '16384x10'
      - series: 'aeropilot_env_live_sessions{job="aeropilot-env",instance="b:9464"}'
        values: '3x10'
      - series: 'aeropilot_env_steps_total{job="aeropilot-env",instance="b:9464"}'
        values: '0+5000x10'
    alert_rule_test:
      - eval_time: 10m
        alertname: AeropilotEnvNearEpisodeLimit
        exp_alerts:
          - exp_labels: {severity: warning, job: aeropilot-env, instance: "a:9464"}
            exp_annotations:
              summary: "a:9464 holds over 90 % of its --max-episodes; add replicas"
      - eval_time: 10m
        alertname: AeropilotEnvStalled
        exp_alerts:
          - exp_labels: {severity: critical, job: aeropilot-env, instance: "a:9464"}
            exp_annotations:
              summary: "a:9464 has open Session streams but takes no steps"

  - interval: 1m
    input_series:
      - series: 'aeropilot_rpc_requests_total{job="aeropilot-env",instance="a:9464",service="aeropilot.v1.EnvService",method="Step",code="OK"}'
        values: '0+100x20'
      - series: 'aeropilot_rpc_requests_total{job="aeropilot-env",instance="a:9464",service="aeropilot.v1.EnvService",method="Step",code="INTERNAL"}'
        values: '0+1x20'
      - series: 'aeropilot_rpc_requests_total{job="aeropilot-env",instance="b:9464",service="aeropilot.v1.EnvService",method="Step",code="OK"}'
        values: '0+100x20'
      - series: 'aeropilot_rpc_requests_total{job="aeropilot-env",instance="b:9464",service="aeropilot.v1.EnvService",method="Step",code="INVALID_ARGUMENT"}'
        values: '0+10x20'
    alert_rule_test:
      - eval_time: 15m
        alertname: AeropilotServerErrors
        exp_alerts:
          - exp_labels: {severity: critical, job: aeropilot-env, instance: "a:9464", method: Step}
            exp_annotations:
              summary: "a:9464 answers Step with server errors"
      - eval_time: 20m
        alertname: AeropilotHighRejectionRatio
        exp_alerts:
          - exp_labels: {severity: warning, job: aeropilot-env, instance: "b:9464", method: Step}
            exp_annotations:
              summary: "over 5 % of Step calls on b:9464 fail"
