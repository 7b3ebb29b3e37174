#!/usr/bin/env python3
"""A plan run sharded through HyperQueue (PyPI `hyperqueue`, an existing scheduler), merged, and
compared byte for byte with the single-process run.

A local HyperQueue server and one worker are started (its Python API's LocalCluster); one job of
N tasks, each task running `host-sim exec PLAN --shard $((HQ_TASK_ID+1))/N` — the shard taken
from the index the scheduler gives the task, as a Slurm array task takes SLURM_ARRAY_TASK_ID.
The parts are merged with `host-sim merge` and must equal `host-sim exec PLAN --shard 1/1`,
merged alone. Skipped with a clear message only if the package cannot be imported.
"""
import subprocess
import tempfile
from pathlib import Path

from ci_common import ROOT, check, finish




def main():
    try:
        import hyperqueue
        from hyperqueue import Job
        from hyperqueue.cluster import LocalCluster, WorkerConfig
    except ImportError as e:
        print(f"SKIP: the hyperqueue package could not be imported ({e}); nothing was run")
        return
    version = getattr(hyperqueue, "__version__", None)
    if version is None:
        from importlib.metadata import version as v
        version = v("hyperqueue")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "host-sim"], cwd=ROOT, check=True)
    hs = str(ROOT / "target/release/host-sim")
    n = 4
    with tempfile.TemporaryDirectory() as t:
        t = Path(t)
        for kind, args in [("robust", ["--shift", "D2D3", "--samples", "24"]),
                           ("sweep", ["--shift", "D2D3", "--param", "KP"]),
                           ("all", ["--throttles", "15,30", "--points", "8", "--samples", "4"])]:
            plan = t / f"{kind}.plan"
            subprocess.run([hs, "plan", kind, *args, "--out", str(plan)], check=True, capture_output=True)
            subprocess.run([hs, "exec", str(plan), "--shard", "1/1", "--out", str(t / f"{kind}-single.part"), "--quiet"],
                           check=True, capture_output=True)
            subprocess.run([hs, "merge", str(t / f"{kind}-single.part"), "--out", str(t / f"{kind}-single.jsonl")],
                           check=True, capture_output=True)
            with LocalCluster(server_dir=str(t / f"hq-{kind}"), worker_config=WorkerConfig(cores=2)) as cluster:
                client = cluster.client()
                job = Job(name=f"{kind}-plan")
                for _ in range(n):
                    job.program(["/bin/sh", "-c",
                                 f'exec "{hs}" exec "{plan}" --shard "$((HQ_TASK_ID + 1))/{n}" --quiet '
                                 f'--out "{t}/{kind}-$((HQ_TASK_ID + 1))-of-{n}.part"'],
                                cwd=str(t))
                submitted = client.submit(job)
                ok = client.wait_for_jobs([submitted])
            check(ok, f"HyperQueue {version}: the {n} tasks of the {kind} plan finished")
            parts = sorted(str(p) for p in t.glob(f"{kind}-*-of-{n}.part"))
            check(len(parts) == n, f"{kind}: {len(parts)} parts written, one per task (shard from HQ_TASK_ID)")
            r = subprocess.run([hs, "merge", *parts, "--out", str(t / f"{kind}-hq.jsonl")], capture_output=True, text=True)
            check(r.returncode == 0, f"{kind}: host-sim merge accepts them {r.stderr.strip()[:200]}")
            a = (t / f"{kind}-single.jsonl").read_bytes()
            b = (t / f"{kind}-hq.jsonl").read_bytes() if (t / f"{kind}-hq.jsonl").exists() else b""
            check(a == b and len(a) > 0,
                  f"{kind}: merged through HyperQueue = the single-process run, byte for byte ({len(b)} bytes)")
    finish("HyperQueue")


if __name__ == "__main__":
    main()
