# Step A of graphs/paper.ron as a Kubernetes Indexed Job: 4 pods, pod I renders tile set I of 4
# of every nband_trace into the bucket (`--shard auto/4` reads JOB_COMPLETION_INDEX). Then
# assemble.yaml. The image (deploy/build-image.sh, deploy/Containerfile) holds the specgraph
# binary and graphs/ in /project (the data tables are compiled into the binary).
#
#   kubectl create secret generic specgraph-s3 --from-literal=AWS_ACCESS_KEY_ID=… \
#       --from-literal=AWS_SECRET_ACCESS_KEY=… --from-literal=AWS_ENDPOINT_URL=https://… \
#       --from-literal=AWS_REGION=…
#   kubectl apply -f deploy/kubernetes/shards.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/specgraph-paper-shards
#   kubectl apply -f deploy/kubernetes/assemble.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: specgraph-paper-shards
spec:
  completionMode: Indexed
  completions: 4      # the shard count: keep it equal to N in `--shard auto/N`
  parallelism: 4
  backoffLimitPerIndex: 2   # a failed (or evicted) shard is re-run alone
  maxFailedIndexes: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: specgraph:latest
          workingDir: /project
          command: ["specgraph"]
          args: ["run", "graphs/paper.ron", "--shard", "auto/4",
                 "--cache", "s3://specgraph/paper", "--local-cache", "/scratch/cache"]
          envFrom:
            - secretRef:
                name: specgraph-s3
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: scratch, mountPath: /scratch}
      volumes:
        - name: scratch
          emptyDir: {}
