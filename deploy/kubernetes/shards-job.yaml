# A sharded tempera render as a Kubernetes Indexed Job: pod I of N runs
# `--shard I/N` (I = JOB_COMPLETION_INDEX, which Kubernetes sets in every
# pod of an Indexed Job) and writes /parts/part-I.part on the shared
# volume. N is `completions`; keep the `/4` in the command and --threads
# (the whole render's: N times the CPUs each pod gets) in step with it.
# A pod that fails is retried for its index alone (backoffLimitPerIndex);
# a re-run shard replaces its part. On deletion or preemption Kubernetes
# sends SIGTERM, on which tempera writes what it has, marked interrupted,
# within the grace period. Merge with merge-job.yaml once this Job is
# complete (see the README).
apiVersion: batch/v1
kind: Job
metadata:
  name: tempera-shards
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 60
      containers:
        - name: shard
          image: tempera:latest
          imagePullPolicy: IfNotPresent
          command: ["sh", "-c"]
          args:
            - >-
              exec tempera render paper --method remlt --mutations-per-pixel 256
              --threads 8 --shard "$JOB_COMPLETION_INDEX/4"
              -o "/parts/part-$JOB_COMPLETION_INDEX.part"
          resources:
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: parts
              mountPath: /parts
      volumes:
        - name: parts
          persistentVolumeClaim:
            claimName: tempera-parts
