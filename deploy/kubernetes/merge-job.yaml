# Merges the parts of tempera-shards (shards-job.yaml) into
# /parts/merged.exr and a PNG preview. Kubernetes Jobs have no dependency
# on other Jobs: apply this once `kubectl wait --for=condition=complete
# job/tempera-shards` has returned (see the README). tempera merge refuses
# to merge if a shard's part is missing or belongs to another render.
apiVersion: batch/v1
kind: Job
metadata:
  name: tempera-merge
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: tempera:latest
          imagePullPolicy: IfNotPresent
          command: ["sh", "-c"]
          args:
            - exec tempera merge -o /parts/merged.exr --png /parts/merged.png /parts/part-*.part
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
          volumeMounts:
            - name: parts
              mountPath: /parts
      volumes:
        - name: parts
          persistentVolumeClaim:
            claimName: tempera-parts
