# Env servers: a Deployment of N replicas behind a headless Service. The
# headless Service (clusterIP: None) makes the cluster DNS answer
# env-server.<namespace>.svc with one A record per ready pod, so the trainer's
# gRPC dns resolver + round_robin sees every replica (a ClusterIP Service
# would hide them behind one virtual IP, and one HTTP/2 connection would pin
# every stream to a single pod).
apiVersion: v1
kind: Service
metadata:
  name: env-server
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: env-server
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
spec:
  replicas: 3
  # A rollout adds the new pod before it removes an old one: the fleet never
  # runs below its size. Workers whose stream was on a removed pod reconnect
  # (round_robin picks a ready pod) and run their abandoned episodes again.
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxSurge: 1, maxUnavailable: 0}
  selector:
    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
      # Prometheus' kubernetes_sd_configs convention (docs/operations.md).
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9464", prometheus.io/path: /metrics}
    spec:
      # Long enough for --drain-s plus --shutdown-grace-s.
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
      containers:
        - name: env-server
          image: aeropilot:latest      # push it to a registry the cluster can pull from
          imagePullPolicy: IfNotPresent
          # --max-episodes and --max-message-bytes are the servers' defaults,
          # stated because the memory below is sized from them.
          # PLAINTEXT, NO TOKEN (--insecure-public), on purpose and only on the
          # pod network: Kubernetes' own gRPC probes below cannot speak TLS,
          # and a token without TLS would cross the network in clear. Anyone
          # who can reach a pod can run episodes and load it. To close that:
          # TLS from a Secret plus --auth-token-file, and exec probes with
          # aeropilot-health-probe --tls-ca (docs/deploy.md, "TLS and a
          # token"); or at least a NetworkPolicy admitting only the trainer.
          # Transport bounds sized to the 256Mi limit below (docs/limits.md,
          # Transport): unread responses at most one message, 1024 calls.
          args: ["aeropilot-env-server", "--address", "0.0.0.0:50051",
                 "--threads", "1", "--drain-s", "5", "--shutdown-grace-s", "10",
                 "--max-episodes", "16384", "--max-message-bytes", "67108864",
                 "--metrics-address", "0.0.0.0:9464",
                 "--insecure-public",
                 "--max-calls", "1024", "--max-unsent-bytes-per-connection", "67108864",
                 "--max-unsent-bytes", "67108864"]
          # Stats.server_id defaults to the host name, which is the pod name.
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          # Kubernetes' own gRPC probe (grpc.health.v1; GA since 1.27). The
          # server reports "aeropilot.v1.EnvService" and "" (the whole
          # server); readiness asks for the service, liveness for the server.
          # Both turn NOT_SERVING on SIGTERM, --drain-s before the shutdown.
          readinessProbe:
            grpc: {port: 50051, service: aeropilot.v1.EnvService}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          # Memory from the load test (docs/hardening.md, "Load";
          # docs/data/load/load_session.json): 17,328 KiB idle and 0.8648 KiB
          # per live episode. At --max-episodes 16384:
          #   17,328 + 16,384 x 0.8648 = 31,497 KiB = 30.8 MiB   -> request 64Mi
          # (twice that: TLS adds ~0.3 MiB per connection, gRPC buffers per
          # stream). The limit adds room for one message of
          # --max-message-bytes received and parsed (2 x 64 MiB):
          #   30.8 + 128 = 158.8 MiB                              -> limit 256Mi
          # CPU: one stepping worker plus the calling thread; no CPU limit
          # (CFS throttling would show as step latency, not save anything).
          resources:
            requests: {cpu: "1", memory: 64Mi}
            limits: {memory: 256Mi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
---
# Voluntary disruptions (node drains, cluster upgrades) take env servers
# down one at a time, whatever the replica count: a trainer loses the
# streams of one pod and places them on the others. maxUnavailable (not
# minAvailable) so that a fleet scaled down to 1 or 2 still drains.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: env-server
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
spec:
  maxUnavailable: 1
  selector:
    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
  # A pod that is not ready serves nothing: evicting it never costs capacity.
  unhealthyPodEvictionPolicy: AlwaysAllow
