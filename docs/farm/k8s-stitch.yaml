# Stitches the 16 tiles of k8s-tiles.yaml (apply once that Job is complete).
apiVersion: batch/v1
kind: Job
metadata:
  name: machband-stitch
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: stitch
          image: machband:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec machband stitch -o /renders/big.exr $(seq -f /renders/tiles/big.%g.exr 0 15)
          volumeMounts:
            - { name: renders, mountPath: /renders }
      volumes:
        - name: renders
          persistentVolumeClaim: { claimName: renders }
