# OptiWorld dataset run as a Kubernetes Indexed Job: one shard per completion index.
#
#   optiworld dataset cases scenes/ --variants full,no-safety --out cases.jsonl
#   (copy cases.jsonl and the scene folders to the volume under /data)
#   kubectl apply -f assets/cluster/k8s_indexed_job.yaml
#   optiworld dataset status /data/run --shards 100
#   optiworld dataset merge /data/run
#
# `dataset run` reads JOB_COMPLETION_INDEX (set by Kubernetes for Indexed Jobs) and the
# shard count from OPTIWORLD_SHARD_COUNT, which must equal `completions`. Failed pods are
# retried (backoffLimitPerIndex); complete cases are skipped on a retry.
apiVersion: batch/v1
kind: Job
metadata:
  name: optiworld-dataset
spec:
  completionMode: Indexed
  completions: 100
  parallelism: 20
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: optiworld
          image: optiworld:latest   # built from the Containerfile (README: "Datasets on a cluster"); push it and name it here
          command: ["optiworld", "dataset", "run", "/data/cases.jsonl", "--out", "/data/run", "--das", "--jobs", "4"]
          env:
            - name: OPTIWORLD_SHARD_COUNT
              value: "100"
          resources:
            requests: { cpu: "4", memory: 8Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: optiworld-data   # ReadWriteMany: every pod writes its cases here
