# A tsm-testbed sweep as a Kubernetes Indexed Job: pod k runs shard k/N with
# N = completions, then a second Job merges the shards (docs/cluster.md).
#
#   kubectl apply -f docs/cluster/sweep_indexed_job.yaml -l step=shards
#   kubectl wait --for=condition=complete job/tsm-sweep --timeout=24h
#   kubectl apply -f docs/cluster/sweep_indexed_job.yaml -l step=merge
# (Applying the whole file at once would start the merge before the shards
# finish; it would then refuse the gap and write nothing.)
#
# The image holds the repository at /work (robots/, scenarios/, sweeps/) and
# the release binary on PATH; the volume "sweep-out" is a ReadWriteMany claim
# every pod mounts at /work/out. A pod that fails is restarted with the same
# index and resumes its CSV (--resume): no case is repeated or lost.
apiVersion: batch/v1
kind: Job
metadata:
  name: tsm-sweep
  labels: {step: shards}
spec:
  completionMode: Indexed
  completions: 32          # N: the number of shards
  parallelism: 32
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: tsm-testbed:latest
          workingDir: /work
          env:
            - name: SPEC
              value: sweeps/default_mass.toml
            - name: SHARDS     # keep equal to completions
              value: "32"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              mkdir -p out/sweep/shards &&
              exec tsm-testbed sweep "$SPEC"
              --shard "$JOB_COMPLETION_INDEX/$SHARDS"
              --threads 2 --resume --quiet
              --out "out/sweep/shards/$(basename "$SPEC" .toml).shard${JOB_COMPLETION_INDEX}of${SHARDS}.csv"
          resources:
            requests: {cpu: "2", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          volumeMounts:
            - {name: sweep-out, mountPath: /work/out}
      volumes:
        - name: sweep-out
          persistentVolumeClaim: {claimName: sweep-out}
---
# After job/tsm-sweep is complete: check the shards cover every case once and
# write the CSV and summary a single-machine sweep would (byte-identical).
apiVersion: batch/v1
kind: Job
metadata:
  name: tsm-sweep-merge
  labels: {step: merge}
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: tsm-testbed:latest
          workingDir: /work
          env:             # keep both equal to the shard Job's SPEC and SHARDS
            - name: SPEC
              value: sweeps/default_mass.toml
            - name: SHARDS
              value: "32"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec tsm-testbed sweep "$SPEC" --quiet
              --merge out/sweep/shards/$(basename "$SPEC" .toml).shard*of${SHARDS}.csv
          volumeMounts:
            - {name: sweep-out, mountPath: /work/out}
      volumes:
        - name: sweep-out
          persistentVolumeClaim: {claimName: sweep-out}
