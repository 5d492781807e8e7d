# Assemble graphs/paper.ron from the shards of shards.yaml in the bucket (computing none; a
# missing shard fails the Job with a message naming it) and run Step B. The outputs are
# written to /project/out in the pod: mount a volume there to keep them.
apiVersion: batch/v1
kind: Job
metadata:
  name: specgraph-paper-assemble
spec:
  backoffLimit: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: assemble
          image: specgraph:latest
          workingDir: /project
          command: ["specgraph"]
          args: ["run", "graphs/paper.ron", "--assemble",
                 "--cache", "s3://specgraph/paper", "--local-cache", "/scratch/cache"]
          envFrom:
            - secretRef:
                name: specgraph-s3
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: scratch, mountPath: /scratch}
            - {name: out, mountPath: /project/out}
      volumes:
        - name: scratch
          emptyDir: {}
        - name: out
          emptyDir: {}   # replace by a PersistentVolumeClaim to keep the images
