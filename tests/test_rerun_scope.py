"""Each rule's lib_hash covers only the library code it runs: an edit of the synthesis module
reruns synthesis and what reads it, never GAN training (the most expensive job), and an edit of
the trainer does rerun training. Checked with dry runs of a finished run against an edited copy
of the library."""

import os
import shutil
import subprocess

import pytest

from conftest import ROOT, snakemake_command
from snakemake_output import scheduled

SMOKE = ["--configfile", str(ROOT / "config" / "smoke.yaml")]
TARGET = "results/surroundings/source/candidates/chunk0"  # synthesis of one scene chunk, after training


@pytest.fixture(scope="module")
def trained(tmp_path_factory, snakemake):
    """A smoke-config run up to the first synthesis chunk (world, masks, photos, structure, GAN)."""
    workdir = tmp_path_factory.mktemp("rerun_scope")
    snakemake(workdir, "--cores", "2", TARGET, *SMOKE)
    return workdir


def _dry_run_with_edited(workdir, tmp_path, module):
    """Rules a dry run schedules when ``module`` (a path under src/hdlane) gains a line."""
    copy = tmp_path / "src"
    shutil.copytree(ROOT / "src" / "hdlane", copy / "hdlane", ignore=shutil.ignore_patterns("__pycache__"))
    with open(copy / "hdlane" / module, "a") as fh:
        fh.write("\n# an edit\n")
    env = {**os.environ, "PYTHONPATH": f"{copy}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run(snakemake_command(workdir, "-n", TARGET, *SMOKE), capture_output=True, text=True,
                          cwd=workdir, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return scheduled(proc.stdout)


def test_finished_run_is_up_to_date(trained, tmp_path):
    proc = subprocess.run(snakemake_command(trained, "-n", TARGET, *SMOKE), capture_output=True, text=True,
                          cwd=trained)
    assert proc.returncode == 0 and not scheduled(proc.stdout), proc.stdout[-2000:]


def test_editing_synthesis_reruns_synthesis_not_gan_training(trained, tmp_path):
    jobs = _dry_run_with_edited(trained, tmp_path, "generator/synthesize.py")
    assert jobs["synthesize"] == 1 and "train_generator" not in jobs, dict(jobs)


def test_editing_the_gan_trainer_reruns_training(trained, tmp_path):
    jobs = _dry_run_with_edited(trained, tmp_path, "generator/train.py")
    assert jobs["train_generator"] == 1 and jobs["synthesize"] == 1, dict(jobs)
