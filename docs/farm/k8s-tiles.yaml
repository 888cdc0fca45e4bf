# A tiled still as a Kubernetes Indexed Job: completion index I renders --tile I/16 into a
# shared volume; a second Job stitches once this one has completed:
#   kubectl apply -f docs/farm/k8s-tiles.yaml
#   kubectl wait --for=condition=complete job/machband-tiles --timeout=24h
#   kubectl apply -f docs/farm/k8s-stitch.yaml
# The image is built from docs/farm/Dockerfile; the scene and tiles live on the
# PersistentVolumeClaim "renders" (ReadWriteMany).
apiVersion: batch/v1
kind: Job
metadata:
  name: machband-tiles
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2      # exit code 1 (I/O, memory) is retried...
  podFailurePolicy:
    rules:
      - action: FailIndex      # ...exit code 2 (bad input) is not
        onExitCodes:
          operator: In
          values: [2]
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: machband:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec machband render /renders/scene.toml --tile "$JOB_COMPLETION_INDEX/16"
              --progress always -o "/renders/tiles/big.$JOB_COMPLETION_INDEX.exr"
          resources:
            requests: { cpu: "4", memory: 8Gi }
          volumeMounts:
            - { name: renders, mountPath: /renders }
      volumes:
        - name: renders
          persistentVolumeClaim: { claimName: renders }
