"""Read the jobs out of Snakemake's console output, so tests assert on what was scheduled.

Snakemake (9.x, checked with 9.27) prints one block per job, in dry runs (``-n``) and real runs:

    [Thu Dec 17 05:32:36 2026]
    rule photos_chunk:                     <- "localrule NAME:" for local rules, "checkpoint NAME:" ...
        input: results/world/source/tiles, ...
        output: results/photos/source/chunk1
        jobid: 14
        wildcards: domain=source, chunk=1
        priority: 1
        ...

and a "Job stats:" table (``job  count`` rows, then ``total``). A rule or wildcard name also occurs
in file paths, so searching the text for it proves nothing; these helpers return the jobs.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

_HEADER = re.compile(r"^(local)?(rule|checkpoint) (?P<rule>\w+):$")
_FIELD = re.compile(r"^    (?P<key>\w+): (?P<value>.*)$")
_STATS_ROW = re.compile(r"^(?P<rule>\w+)\s+(?P<count>\d+)$")
_RULE_DEF = re.compile(r"^[ ]*(rule|checkpoint) (?P<rule>\w+):", re.MULTILINE)  # indented: under an if
RULES_DIR = Path(__file__).resolve().parents[1] / "workflow" / "rules"


@lru_cache(maxsize=None)  # the rule files do not change during a test session
def workflow_rules(rules_dir: Path = RULES_DIR) -> frozenset[str]:
    """Every rule and checkpoint the workflow's rule files define."""
    names = {m["rule"] for smk in rules_dir.glob("*.smk") for m in _RULE_DEF.finditer(smk.read_text())}
    assert names, f"no rule definitions found under {rules_dir}"
    return frozenset(names)


class Schedule(Counter):
    """{rule: jobs} that refuses a rule the workflow does not define: asking how many jobs a renamed
    rule got would otherwise read 0 and pass every "not scheduled" check."""

    def __init__(self, counts, rules: frozenset[str]):
        super().__init__(counts)
        self.rules = rules

    def _known(self, rule) -> str:
        if rule not in self.rules:
            raise KeyError(f"the workflow has no rule {rule!r} (renamed?); it has {sorted(self.rules)}")
        return rule

    def __missing__(self, rule):
        self._known(rule)
        return 0

    def __contains__(self, rule) -> bool:
        return super().__contains__(self._known(rule))


@dataclass
class Job:
    rule: str
    local: bool
    fields: dict[str, str] = field(default_factory=dict)

    @property
    def jobid(self) -> int:
        return int(self.fields["jobid"])

    @property
    def wildcards(self) -> dict[str, str]:
        text = self.fields.get("wildcards", "")
        return dict(part.split("=", 1) for part in text.split(", ")) if text else {}

    @property
    def priority(self) -> int | None:
        return int(self.fields["priority"]) if "priority" in self.fields else None

    def files(self, key: str) -> list[str]:
        """The job's ``input`` / ``output`` / ``log`` paths."""
        text = self.fields.get(key, "")
        return text.split(", ") if text else []

    @property
    def resources(self) -> dict[str, str]:
        text = self.fields.get("resources", "")
        return dict(part.split("=", 1) for part in text.split(", ") if "=" in part) if text else {}


def parse_jobs(text: str) -> list[Job]:
    """Every job block in Snakemake's output (stdout of a dry run; stderr of a real run)."""
    jobs: list[Job] = []
    current: Job | None = None
    for line in text.splitlines():
        header = _HEADER.match(line)
        if header:
            current = Job(header["rule"], local=bool(header.group(1)))
            jobs.append(current)
            continue
        match = _FIELD.match(line) if current is not None else None
        if match:
            current.fields[match["key"]] = match["value"]
        else:
            current = None
    for job in jobs:
        assert "jobid" in job.fields, f"job block of rule {job.rule} without a jobid: Snakemake's format changed?"
    return jobs


def job_stats(text: str) -> Counter:
    """The first "Job stats:" table as {rule: count} (without the total, which is checked)."""
    lines = text.splitlines()
    if "Job stats:" not in lines:
        return Counter()
    rows = iter(lines[lines.index("Job stats:") + 1:])
    assert next(rows).split() == ["job", "count"] and set(next(rows).replace(" ", "")) == {"-"}
    counts: Counter = Counter()
    for line in rows:
        row = _STATS_ROW.match(line.strip())
        assert row, f"unexpected line in Snakemake's job stats: {line!r}"
        if row["rule"] == "total":
            assert int(row["count"]) == sum(counts.values()), "job stats total differs from its rows"
            return counts
        counts[row["rule"]] = int(row["count"])
    raise AssertionError("Snakemake's job stats table has no total row")


def scheduled(text: str, rules: frozenset[str] | None = None) -> Schedule:
    """{rule: number of jobs} of a dry run, from the job blocks, checked against the job stats table;
    asking for a rule the workflow (``rules``, default: its rule files) does not define raises."""
    counts = Counter(job.rule for job in parse_jobs(text))
    stats = job_stats(text)
    assert counts == stats, f"job blocks {dict(counts)} differ from the job stats {dict(stats)}"
    return Schedule(counts, rules if rules is not None else workflow_rules())


def jobs_of(text: str, rule: str) -> list[Job]:
    if rule not in workflow_rules():
        raise KeyError(f"the workflow has no rule {rule!r} (renamed?)")
    return [job for job in parse_jobs(text) if job.rule == rule]
