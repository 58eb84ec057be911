# One training run as a Job: runs to completion, writes
# /var/lib/aeropilot/runs/<name> on the runs volume. It reaches every env
# server pod through the headless Service (dns:///env-server:50051 with
# round_robin); workers-per-target Session streams are spread over them.
#
# Restarts resume: the run directory is on the PVC, and the trainer is started
# with --resume on it, which continues from state.apck when an earlier pod
# left one and starts at episode 0 when there is none (the first pod, or one
# killed before its first checkpoint; docs/trainer.md, "Crash consistency").
# A new run needs a new Job name and run directory.
apiVersion: batch/v1
kind: Job
metadata:
  name: aeropilot-train
  labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: trainer}
spec:
  # A failed pod (crash, OOM kill, exit 3 when every env server was gone too
  # long) is replaced, and the replacement resumes; after 3 the run is looked at.
  backoffLimit: 3
  # The replacement starts only once the failed pod is gone: never two
  # trainers writing one run directory.
  podReplacementPolicy: Failed
  podFailurePolicy:
    rules:
      # Exit 2 is a bad configuration: a retry cannot fix it.
      - action: FailJob
        onExitCodes: {containerName: trainer, operator: In, values: [2]}
      # Evicted, preempted, node drained: not the run's fault, so it does not
      # count against backoffLimit (the trainer saved its state on SIGTERM).
      - action: Ignore
        onPodConditions: [{type: DisruptionTarget}]
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels: {app.kubernetes.io/name: aeropilot, app.kubernetes.io/component: trainer}
    spec:
      restartPolicy: Never
      # SIGTERM: the trainer writes state.apck (replay buffer included) and
      # exits 130; a full 500,000-transition state is 68 MB to fsync.
      terminationGracePeriodSeconds: 60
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
                 "--out", "/var/lib/aeropilot/runs/k8s-aeropilot-seed1",
                 "--resume", "/var/lib/aeropilot/runs/k8s-aeropilot-seed1"]
          # Memory, measured (aeropilot-train under /usr/bin/time -v, 26,000
          # episodes into a full replay buffer, state saved at the end): peak
          # RSS 336,240 KiB = 328 MiB. The buffer is agent.replay_capacity
          # 500,000 x 34 float32 (obs 3 + critic features 11, twice; action 4;
          # reward; done) = 64.8 MiB, and a checkpoint holds copies of it
          # while it writes state.apck (68 MB).                -> request 512Mi
          # The peak grows about 0.6 KiB per transition of capacity: 1Gi holds
          # a replay_capacity up to about 1.5 million.         -> limit 1Gi
          # CPU: the gradient step is single-threaded (docs/deploy.md).
          resources:
            requests: {cpu: "1", memory: 512Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: [ALL]}
          volumeMounts:
            - name: runs
              mountPath: /var/lib/aeropilot/runs
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeropilot-runs}
