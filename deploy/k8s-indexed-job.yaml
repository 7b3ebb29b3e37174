# A plan run as a Kubernetes Indexed Job: one pod per shard (JOB_COMPLETION_INDEX 0..N-1 is
# shard index+1 of N), parts on a shared volume, then the merge as a second Job.
#
#   host-sim plan robust --shift D2D3 --samples 4096 --out /campaign/campaign.plan   (on the volume)
#   kubectl apply -f deploy/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/shift-campaign --timeout=2h
#   kubectl apply -f deploy/k8s-merge-job.yaml
#
# `completions` is N: keep it equal to SHARDS below. A pod that fails is retried
# (backoffLimitPerIndex); its part is written whole or not at all, and the same bytes again.
apiVersion: batch/v1
kind: Job
metadata:
  name: shift-campaign
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: shift-calibration:latest   # an image with host-sim on its PATH
          env:
            - name: SHARDS
              value: "16"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              K=$((JOB_COMPLETION_INDEX + 1));
              exec host-sim exec /campaign/campaign.plan --shard "$K/$SHARDS" --quiet
              --out "/campaign/campaign.plan.part-$K-of-$SHARDS.jsonl"
          resources:
            requests: { cpu: "2", memory: "512Mi" }
          volumeMounts:
            - { name: campaign, mountPath: /campaign }
      volumes:
        - name: campaign
          persistentVolumeClaim: { claimName: shift-campaign }
