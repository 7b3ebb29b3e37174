# The merge after deploy/k8s-indexed-job.yaml has completed: every case exactly once, or a
# refusal naming the missing, duplicated or corrupted cases (the Job then fails).
apiVersion: batch/v1
kind: Job
metadata:
  name: shift-campaign-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: shift-calibration:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec host-sim merge /campaign/campaign.plan.part-*-of-16.jsonl --out /campaign/runs.jsonl
          volumeMounts:
            - { name: campaign, mountPath: /campaign }
      volumes:
        - name: campaign
          persistentVolumeClaim: { claimName: shift-campaign }
