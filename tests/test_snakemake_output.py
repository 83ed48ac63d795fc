"""The helpers that read Snakemake's console output must fail loudly, not read a renamed rule as 0."""

import pytest

from snakemake_output import jobs_of, scheduled, workflow_rules

DRY_RUN = """Building DAG of jobs...
Job stats:
job               count
--------------  -------
train_detector        2
metrics               1
total                 3

[Mon Dec 21 20:36:34 2026]
rule train_detector:
    output: results/detector/a/model.pt
    jobid: 3
    wildcards: run=a

[Mon Dec 21 20:36:34 2026]
rule train_detector:
    output: results/detector/b/model.pt
    jobid: 4
    wildcards: run=b

[Mon Dec 21 20:36:34 2026]
localrule metrics:
    output: results/metrics.json
    jobid: 0
"""


def test_the_workflow_rules_are_read_from_the_rule_files():
    rules = workflow_rules()
    assert {"world", "train_generator", "train_detector", "metrics"} <= rules


def test_scheduled_counts_jobs_and_refuses_a_rule_the_workflow_does_not_define():
    jobs = scheduled(DRY_RUN)
    assert jobs["train_detector"] == 2 and jobs["metrics"] == 1
    assert jobs["world"] == 0 and "world" not in jobs and "metrics" in jobs  # defined, not scheduled
    with pytest.raises(KeyError, match="no rule 'train_detectors'"):
        jobs["train_detectors"]
    with pytest.raises(KeyError, match="no rule 'train_generators'"):
        "train_generators" in jobs  # noqa: B015
    with pytest.raises(KeyError, match="renamed"):
        jobs_of(DRY_RUN, "predictions")
    assert [j.wildcards["run"] for j in jobs_of(DRY_RUN, "train_detector")] == ["a", "b"]


def test_job_blocks_that_disagree_with_the_job_stats_fail():
    with pytest.raises(AssertionError, match="differ from the job stats"):
        scheduled(DRY_RUN.replace("train_detector        2", "train_detector        1").replace("total   ", "total   ")
                  .replace("total                 3", "total                 2"))
