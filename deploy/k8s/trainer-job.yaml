# One training run as a Job: runs once to completion, writes
# /var/lib/aeropilot/runs/<name> on the runs volume. It reaches every env
# server pod through the headless Service (dns:///env-server:50051 with
# round_robin); workers-per-target Session streams are spread over them.
apiVersion: batch/v1
kind: Job
metadata:
  name: aeropilot-train
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: trainer}
spec:
  backoffLimit: 0            # a failed run is looked at, not silently repeated
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: trainer}
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: trainer
          image: aeropilot:latest
          imagePullPolicy: IfNotPresent
          args: ["aeropilot-train",
                 "--config", "/usr/local/share/aeropilot/configs/aeropilot.yaml",
                 "--target", "dns:///env-server:50051",
                 "--workers-per-target", "6",
                 "--seed", "1",
                 "--out", "/var/lib/aeropilot/runs/k8s-aeropilot-seed1"]
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 4Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: [ALL]}
          volumeMounts:
            - name: runs
              mountPath: /var/lib/aeropilot/runs
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeropilot-runs}
