# Scale workers on the coordinator's queue: one worker per 4 queued segments (a worker with
# --capacity 2 drains that in two rounds), between 1 and 20 workers. The metric
# lodge_segments_queued (coordinator/metrics.h) reaches the HPA as an External metric through
# prometheus-adapter, e.g. with this rule in its config:
#   externalRules:
#     - seriesQuery: 'lodge_segments_queued'
#       metricsQuery: 'sum(lodge_segments_queued)'
#       name: {as: lodge_segments_queued}
# (keda/scaledobject.yaml does the same with KEDA and can scale to zero.)
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: lodge-worker
  labels:
    app.kubernetes.io/name: lodge
    app.kubernetes.io/component: worker
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: lodge-worker
  minReplicas: 1
  maxReplicas: 20
  metrics:
    - type: External
      external:
        metric:
          name: lodge_segments_queued
        target:
          type: AverageValue
          averageValue: "4"
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
