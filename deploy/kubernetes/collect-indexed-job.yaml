# Collection of Table 3's suite as a Kubernetes Indexed Job: 8 pods, one shard each
# (JOB_COMPLETION_INDEX is the shard), writing to a shared volume; train afterwards on the
# merged folders (deploy/slurm/train.sbatch shows the command). The image holds the repository
# with target/release/bbsea built (scripts/run.sh's build) and its .venv/libtorch.
apiVersion: batch/v1
kind: Job
metadata:
  name: bbsea-collect
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: collect
          image: bbsea:latest
          workingDir: /bbsea
          env:
            - name: BBSEA
              value: /bbsea/target/release/bbsea
            - name: OMP_WAIT_POLICY
              value: PASSIVE
          command: ["bash", "-c"]
          args:
            - deploy/collect-shard.sh "$JOB_COMPLETION_INDEX" 8 /data/bbsea-shards suites/table3.json --jobs 2
          resources:
            requests: { cpu: "2", memory: 4Gi }
            limits: { cpu: "2", memory: 4Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: bbsea-data
