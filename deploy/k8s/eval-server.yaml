# The eval server: one replica (evaluations are independent calls; scale it
# like the env servers if many run at once) behind a normal ClusterIP
# Service, reading checkpoints from the runs volume.
apiVersion: v1
kind: Service
metadata:
  name: eval-server
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}
spec:
  selector: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
---
apiVersion: apps/v1
kind: Deployment
metadata:
  name: eval-server
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: eval-server}
      # Prometheus' kubernetes_sd_configs convention (docs/operations.md).
      annotations: {prometheus.io/scrape: "true", prometheus.io/port: "9464", prometheus.io/path: /metrics}
    spec:
      # Long enough for --drain-s plus --shutdown-grace-s.
      terminationGracePeriodSeconds: 20
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: eval-server
          image: aeropilot:latest
          imagePullPolicy: IfNotPresent
          # PLAINTEXT, NO TOKEN (--insecure-public), on purpose and only on the
          # pod network: Kubernetes' gRPC probes cannot speak TLS. See
          # env-server.yaml and docs/deploy.md ("TLS and a token") to close it.
          args: ["aeropilot-eval-server", "--address", "0.0.0.0:50051",
                 "--baseline-table", "/usr/local/share/aeropilot/baseline_gains.csv",
                 "--checkpoint-dir", "/var/lib/aeropilot/runs", "--drain-s", "5", "--shutdown-grace-s", "10",
                 "--metrics-address", "0.0.0.0:9464", "--insecure-public"]
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics
              containerPort: 9464
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          # Memory, measured (VmHWM of the server, aeropilot-evaluate with a
          # trained actor): 16,640 KiB idle, 18,324 KiB after a 200-start call,
          # 26,480 KiB after a 20,000-start call: about 0.41 KiB per episode
          # of a call. At --max-episodes (100,000 per call, the default):
          #   16.3 MiB + 100,000 x 0.41 KiB = 56 MiB            -> request 128Mi
          # (two such calls at once). The limit leaves room for concurrent
          # calls that return recorded trajectories, whose replies may reach
          # --max-message-mb (256 MiB) each.                      -> limit 2Gi
          resources:
            requests: {cpu: "1", memory: 128Mi}
            limits: {memory: 2Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
          volumeMounts:
            - name: runs
              mountPath: /var/lib/aeropilot/runs
              readOnly: true
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeropilot-runs, readOnly: true}
