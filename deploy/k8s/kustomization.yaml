# kubectl apply -k deploy/k8s/   (the image name can be set here with images:)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - runs-volume.yaml
  - env-server.yaml
  - eval-server.yaml
  - trainer-job.yaml
