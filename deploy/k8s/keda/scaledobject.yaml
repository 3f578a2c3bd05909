# The KEDA alternative to ../worker-hpa.yaml (use one of them, not both): scales lodge-worker
# on lodge_segments_queued read straight from Prometheus, down to zero workers when idle.
#   kubectl apply -f deploy/k8s/keda/scaledobject.yaml   (after deleting the HPA)
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: lodge-worker
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: worker
spec:
  scaleTargetRef:
    name: lodge-worker
  minReplicaCount: 0
  maxReplicaCount: 20
  cooldownPeriod: 300
  triggers:
    - type: prometheus
      metadata:
        serverAddress: http://prometheus-server.monitoring.svc:9090
        query: sum(lodge_segments_queued)
        threshold: "4"
