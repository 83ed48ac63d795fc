"""The smoke workflow on a real SLURM cluster (snakemake-executor-plugin-slurm, profiles/slurm).

Opt-in: runs when HDLANE_SLURM=1 and a cluster answers (``.ci/slurm-up`` brings one up on this
host; ``.ci/run`` does both). Every job goes through sbatch; the deterministic outputs must be
byte-identical to a local run of the same target, and both runs score the same frames.
"""

import hashlib
import json
import os
import re
import shutil
import subprocess

import pytest

from conftest import ROOT
from snakemake_output import parse_jobs

pytestmark = pytest.mark.skipif(os.environ.get("HDLANE_SLURM") != "1" or shutil.which("sbatch") is None,
                                reason="SLURM run is opt-in: HDLANE_SLURM=1 after .ci/slurm-up")

# What snakemake-executor-plugin-slurm (1.4) logs: once per run, and per job it passed to sbatch
# (the Snakemake job id, then the id sbatch returned). Every sbatch call names the job after the run ID.
RUN_ID = re.compile(r"SLURM run ID: ([0-9a-f-]{36})")
SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\d+)\b")
GPU_RULES = {"train_generator", "synthesize", "train_detector", "predict"}  # profiles/slurm's GPU partition

# Outputs that do not depend on thread counts (the profile gives training 8 threads).
DETERMINISTIC = ("results/world", "results/masks", "results/photos", "results/targets", "results/structure",
                 "results/surroundings/source/scenes.parquet")


def _digests(root):
    out = {}
    for rel in DETERMINISTIC:
        path = root / rel
        files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
        for f in files:
            out[str(f.relative_to(root))] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


# One painted row scored on one target: every stage of the chain and each of the GPU rules, in ~30
# jobs (results/metrics.json is ~200 at the smoke size, each job an sbatch round trip and a status
# poll on a 2-core CI runner; the local smoke_run fixture of test_workflow.py covers the whole table).
TARGET = "results/evaluation/ours-source-s0/culane.json"


def test_smoke_config_on_slurm_matches_a_local_run(tmp_path, snakemake):
    assert subprocess.run(["sinfo"], capture_output=True).returncode == 0, "no SLURM controller answers"
    smoke = ["--configfile", str(ROOT / "config" / "smoke.yaml")]
    local, cluster = tmp_path / "local", tmp_path / "slurm"
    local.mkdir()
    cluster.mkdir()
    snakemake(local, "--cores", "2", TARGET, *smoke)
    proc = snakemake(cluster, "--profile", str(ROOT / "profiles" / "slurm"), TARGET, *smoke)
    log = proc.stdout + proc.stderr
    # Every job of the run went through sbatch, none ran locally: each job Snakemake started has
    # the plugin's submission line with its SLURM job id (a retried job has several).
    [run_id] = RUN_ID.findall(log)
    submitted: dict[int, list[str]] = {}
    for job, slurm_id in SUBMITTED.findall(log):
        submitted.setdefault(int(job), []).append(slurm_id)
    jobs = {job.jobid: job for job in parse_jobs(log)}
    assert len(jobs) >= 20 and not [j.rule for j in jobs.values() if j.local]
    assert GPU_RULES <= {j.rule for j in jobs.values()}
    assert set(submitted) == set(jobs), "jobs without an sbatch submission ran locally"
    # ... and the scheduler's accounting knows exactly those jobs, under this run's name, each
    # finished, on the partition the profile gives its rule.
    ids = [i for slurm_ids in submitted.values() for i in slurm_ids]
    sacct = subprocess.run(["sacct", "-X", "-n", "--parsable2", "--format=JobID,JobName,State,Partition",
                            "-j", ",".join(ids)], capture_output=True, text=True, check=True).stdout
    accounted = {row.split("|")[0]: row.split("|")[1:] for row in sacct.splitlines() if row}
    assert set(accounted) == set(ids)
    for jobid, job in jobs.items():
        name, state, partition = accounted[submitted[jobid][-1]]
        assert (name, state) == (run_id, "COMPLETED"), (job.rule, jobid, name, state)
        assert partition == ("gpu" if job.rule in GPU_RULES else "cpu"), (job.rule, partition)
    a, b = _digests(local), _digests(cluster)
    assert a and a == b
    # Scored alike: the same frames and ground truth (the scores themselves depend on the thread
    # count training had)
    sa, sb = (json.loads((root / TARGET).read_text()) for root in (local, cluster))
    assert [f[:3] for f in sa["frames"]] == [f[:3] for f in sb["frames"]] and len(sa["frames"]) > 0
