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
  selector:
    matchLabels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: env-server}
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
          args: ["aeropilot-env-server", "--address", "0.0.0.0:50051",
                 "--threads", "1", "--drain-s", "5", "--shutdown-grace-s", "10"]
          # Stats.server_id defaults to the host name, which is the pod name.
          ports:
            - name: grpc
              containerPort: 50051
          # Kubernetes' own gRPC probe (grpc.health.v1; GA since 1.27).
          readinessProbe:
            grpc: {port: 50051}
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc: {port: 50051}
            initialDelaySeconds: 5
            periodSeconds: 10
            failureThreshold: 3
          resources:
            requests: {cpu: "1", memory: 256Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: [ALL]}
