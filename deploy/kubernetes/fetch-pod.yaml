# A pod that mounts the parts volume so that `kubectl cp` can copy the
# merged image out; delete it afterwards.
apiVersion: v1
kind: Pod
metadata:
  name: tempera-fetch
spec:
  restartPolicy: Never
  containers:
    - name: fetch
      image: busybox:1.36
      command: ["sleep", "3600"]
      volumeMounts:
        - name: parts
          mountPath: /parts
  volumes:
    - name: parts
      persistentVolumeClaim:
        claimName: tempera-parts
