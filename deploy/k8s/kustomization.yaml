# lodge.cpp on Kubernetes: `kubectl apply -k deploy/k8s` (README "From one machine to a
# cluster"). Before applying: build and push the image (deploy/container/Dockerfile) and set it
# below, copy the bundle into the lodge-models volume, and make the CURVE keys in keys/:
#   lodge keygen -o keys/coordinator && lodge keygen -o keys/worker && lodge keygen -o keys/client
#   cat keys/worker.pub > keys/workers.allow && cat keys/client.pub > keys/clients.allow
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: lodge
resources:
  - models-pvc.yaml
  - coordinator-statefulset.yaml
  - coordinator-services.yaml
  - worker-deployment.yaml
  - worker-hpa.yaml
# The CURVE keys: one Secret, mounted read-only at /etc/lodge/keys by both workloads.
secretGenerator:
  - name: lodge-curve-keys
    files:
      - keys/coordinator.key
      - keys/coordinator.pub
      - keys/worker.key
      - keys/workers.allow
      - keys/clients.allow
generatorOptions:
  disableNameSuffixHash: true
images:
  - name: lodge
    newName: registry.example.com/lodge
    newTag: latest
