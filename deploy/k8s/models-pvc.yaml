# The model bundle, read by the coordinator and every worker (they must run the same file:
# workers with another SHA-256 are refused at READY). ReadOnlyMany needs a storage class that
# offers it (NFS, CephFS, a cloud file store); copy the bundle in once, e.g. with a helper pod:
#   kubectl cp models/lodge.safetensors <pod>:/models/lodge.safetensors
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: lodge-models
  labels:
    app.kubernetes.io/name: lodge
spec:
  accessModes: ["ReadOnlyMany"]
  resources:
    requests:
      storage: 2Gi
