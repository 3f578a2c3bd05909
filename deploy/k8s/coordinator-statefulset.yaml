# The coordinator: one replica (it owns the SQLite job store), a StatefulSet so its volume
# (store + outputs) follows it across restarts; unfinished jobs resume on the next start.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: lodge-coordinator
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: coordinator
spec:
  serviceName: lodge-coordinator-headless
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: lodge
      app.kubernetes.io/component: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: lodge
        app.kubernetes.io/component: coordinator
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      terminationGracePeriodSeconds: 30
      containers:
        - name: coordinator
          image: lodge
          args: ["coordinator",
                 "--model", "/models/lodge.safetensors",
                 "--workers-bind", "tcp://*:5555",
                 "--clients-bind", "tcp://*:5556",
                 "--metrics-bind", "0.0.0.0:9464",
                 "--store", "/var/lib/lodge/jobs.db",
                 "--output-dir", "/var/lib/lodge/output",
                 "--curve-key", "/etc/lodge/keys/coordinator.key",
                 "--allow-workers", "/etc/lodge/keys/workers.allow",
                 "--allow-clients", "/etc/lodge/keys/clients.allow"]
          ports:
            - {name: workers, containerPort: 5555, protocol: TCP}
            - {name: clients, containerPort: 5556, protocol: TCP}
            - {name: metrics, containerPort: 9464, protocol: TCP}
          livenessProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 10
            failureThreshold: 3
          readinessProbe:
            tcpSocket: {port: clients}
            periodSeconds: 5
          startupProbe:
            httpGet: {path: /healthz, port: metrics}
            periodSeconds: 2
            failureThreshold: 60
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /var/lib/lodge}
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
              - {key: coordinator.key, path: coordinator.key}
              - {key: workers.allow, path: workers.allow}
              - {key: clients.allow, path: clients.allow}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 20Gi
