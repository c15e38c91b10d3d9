# The shared volume for the shards' parts and the merged image: every
# shard's pod and the merge's mount it, so it must be ReadWriteMany (NFS,
# CephFS, a cloud file store; set storageClassName to one your cluster has).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: tempera-parts
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 2Gi
