# Where trainer Jobs write their run directories and the eval server reads
# checkpoints (Policy.checkpoint_path). ReadWriteMany needs a storage class
# that offers it (NFS, CephFS, ...); on one node ReadWriteOnce also works.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: aeropilot-runs
  labels: {app.kubernetes.io/name: aeropilot}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 5Gi}
