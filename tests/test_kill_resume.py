"""Crash consistency (benchmarks/kill_resume.py): SIGKILL to the whole pipeline at seeded random
moments, a rerun after each, and the result equals an uninterrupted run's file for file."""

import importlib.util
import sys

from conftest import ROOT


def _harness():
    spec = importlib.util.spec_from_file_location("kill_resume", ROOT / "benchmarks" / "kill_resume.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_random_kills_of_the_pipeline_change_no_result(tmp_path, snakemake):
    # `snakemake` marks this a workflow test; the harness starts Snakemake itself (it must own the
    # process group it kills).
    harness = _harness()
    args = [harness.DEFAULT_TARGET, "--configfile", str(ROOT / "config" / "smoke.yaml")]
    out = harness.run_with_kills(tmp_path, args, kills=3, seed=0)
    landed = [k for k in out.kills if k.landed]
    # Kills are timed from the uninterrupted run; on a machine faster than that moment the run can
    # finish before the last kill, so what must hold is that kills landed and changed nothing.
    assert landed and len(out.kills) <= 3, out.kills
    assert any(k.in_flight for k in landed), "no kill landed while a job was writing"
    assert not out.refused, out.refused
    assert not any(out.differ.values()), out.differ
    assert not out.leftovers, out.leftovers
