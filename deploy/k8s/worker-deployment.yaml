# Workers: stateless, any number (scaled by worker-hpa.yaml). Each computes --capacity segments
# at once with --threads threads each, so it requests capacity x threads CPUs. SIGTERM (scale
# down, rollout) makes a worker hand its segments back; they are requeued at once.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: lodge-worker
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: worker
spec:
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lodge
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lodge
        app.kubernetes.io/component: worker
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: worker
          image: lodge
          args: ["worker",
                 "--connect", "tcp://lodge-coordinator:5555",
                 "--model", "/models/lodge.safetensors",
                 "--capacity", "2",
                 "--threads", "2",
                 "--server-key", "/etc/lodge/keys/coordinator.pub",
                 "--key", "/etc/lodge/keys/worker.key"]
          resources:
            requests: {cpu: "4", memory: 2Gi}
            limits: {cpu: "4", memory: 4Gi}
          volumeMounts:
            - {name: models, mountPath: /models, readOnly: true}
            - {name: curve-keys, mountPath: /etc/lodge/keys, readOnly: true}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: lodge-models, readOnly: true}
        - name: curve-keys
          secret:
            secretName: lodge-curve-keys
            defaultMode: 0440  # group-readable: fsGroup 10001
            items:
              - {key: coordinator.pub, path: coordinator.pub}
              - {key: worker.key, path: worker.key}
