# lodge-coordinator: what workers (5555), clients (5556) and Prometheus (9464) connect to.
# lodge-coordinator-headless: the StatefulSet's governing service (stable pod DNS name).
apiVersion: v1
kind: Service
metadata:
  name: lodge-coordinator
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: coordinator
spec:
  selector:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: coordinator
  ports:
    - {name: workers, port: 5555, targetPort: workers}
    - {name: clients, port: 5556, targetPort: clients}
    - {name: metrics, port: 9464, targetPort: metrics}
---
apiVersion: v1
kind: Service
metadata:
  name: lodge-coordinator-headless
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: coordinator
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: coordinator
  ports:
    - {name: workers, port: 5555, targetPort: workers}
