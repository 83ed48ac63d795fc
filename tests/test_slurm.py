"""The smoke workflow on a real SLURM cluster (snakemake-executor-plugin-slurm, profiles/slurm).

Opt-in: runs when HDLANE_SLURM=1 and a cluster answers (``.ci/slurm-up`` brings one up on this
host; ``.ci/run`` does both). Every job goes through sbatch; the deterministic outputs must be
byte-identical to a local run of the same config, and every experiment must be scored.
"""

import hashlib
import json
import os
import shutil
import subprocess

import pytest

from conftest import ROOT, run_snakemake

pytestmark = pytest.mark.skipif(os.environ.get("HDLANE_SLURM") != "1" or shutil.which("sbatch") is None,
                                reason="SLURM run is opt-in: HDLANE_SLURM=1 after .ci/slurm-up")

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


def test_smoke_config_on_slurm_matches_a_local_run(tmp_path):
    assert subprocess.run(["sinfo"], capture_output=True).returncode == 0, "no SLURM controller answers"
    smoke = ["--configfile", str(ROOT / "config" / "smoke.yaml")]
    local, cluster = tmp_path / "local", tmp_path / "slurm"
    local.mkdir()
    cluster.mkdir()
    run_snakemake(local, "--cores", "2", "results/metrics.json", *smoke)
    proc = run_snakemake(cluster, "--profile", str(ROOT / "profiles" / "slurm"), "results/metrics.json", *smoke)
    log = proc.stdout + proc.stderr
    assert "sbatch" in log or "SLURM" in log or "slurm" in log
    # Every job went through the scheduler: its accounting knows the jobs of this run.
    sacct = subprocess.run(["sacct", "-X", "-n", "--parsable2", "--format=JobName,State,Partition",
                            "--starttime", "now-2hours"], capture_output=True, text=True).stdout
    assert sacct.count("COMPLETED") >= 20
    assert "gpu" in sacct  # detector training / inference asked for the GPU partition
    a, b = _digests(local), _digests(cluster)
    assert a and a == b
    ma = json.loads((local / "results" / "metrics.json").read_text())
    mb = json.loads((cluster / "results" / "metrics.json").read_text())
    assert set(ma["experiments"]) == set(mb["experiments"])
    for name in ma["experiments"]:
        assert set(ma["experiments"][name]) == set(mb["experiments"][name])
