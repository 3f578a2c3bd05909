# The model bundle, read by the coordinator and every worker (they must run the same file:
# workers with another SHA-256 are refused at READY); both mount it read-only. ReadWriteMany (to
# copy the bundle in once, README "Kubernetes") needs a storage class that offers it (NFS,
# CephFS, a cloud file store).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lodge-models
  labels:
    app.kubernetes.io/name: lodge
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 2Gi
