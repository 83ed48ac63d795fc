"""Where the time of a run goes: per-rule wall/CPU time and memory, the critical path, idle cores.

Reads two things a Snakemake run leaves behind, as plain files:

* the benchmark files (``results/benchmarks/<rule>/<name>.tsv``: ``s`` wall seconds, ``cpu_time``,
  ``max_rss`` MB, ... one row per run of the job), and
* the run's job records (``.snakemake/metadata/<base64 output path>``, JSON with ``rule``,
  ``input``, ``log``, ``starttime``, ``endtime``), which give every job's start and end and which
  files it read, so the job graph can be rebuilt.

A job's benchmark file is found from its log (``results/logs/X/Y.log`` <-> ``results/benchmarks/X/Y.tsv``,
the workflow's naming rule). From them:

* **per rule** (shards summed): jobs, wall seconds, CPU seconds, peak memory (largest job), and the
  ``mem_mb`` the rule asks for beside it;
* **critical path**: the chain of dependent jobs with the largest summed wall time (the run can
  never be shorter than this, whatever the cores);
* **idle core time** over the run's makespan, two ways: *allocated* (cores no running job had
  reserved: a 2-thread job waiting while 1-thread jobs run shows up here) and *measured*
  (cores x makespan - CPU seconds of all jobs).

Only the jobs of the latest run are timed: records whose start lies within the span of the most
recent chain of overlapping or back-to-back jobs (a gap over ``session_gap_s`` starts a new run).
Its cores are the run's own (``Provided cores`` in the Snakemake log that started it,
``.snakemake/log/<start time>.snakemake.log``), not those of the command that builds the table: a
table built with ``--cores 1`` after a 2-core run describes the 2-core run.
"""

from __future__ import annotations

import base64
import csv
import json
import re
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from ..core.errors import InputError
from ..core.io import atomic_path, write_json, write_text
from .figures import pyplot, save_figure


@dataclass
class Job:
    rule: str
    start: float
    end: float
    outputs: list[str] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)
    log: str | None = None
    threads: int = 1
    cpu_s: float | None = None
    max_rss_mb: float | None = None

    @property
    def wall_s(self) -> float:
        return self.end - self.start


def read_jobs(metadata_dir: str | Path) -> list[Job]:
    """Jobs from Snakemake's per-output records (outputs of one job share its times)."""
    metadata_dir = Path(metadata_dir)
    if not metadata_dir.is_dir():
        raise InputError(metadata_dir, "no Snakemake job records here (run the workflow first)")
    jobs: dict[tuple, list[Job]] = {}
    for path in sorted(metadata_dir.iterdir()):
        try:
            record = json.loads(path.read_text())
            output = base64.b64decode(path.name).decode()
        except (ValueError, UnicodeDecodeError, OSError):
            continue  # not a job record (Snakemake keeps other files here too)
        if not isinstance(record, dict) or record.get("incomplete") or record.get("starttime") is None:
            continue
        # The outputs of one job share its hash; their start and end times differ by micro- to
        # milliseconds (a folder output is stamped after the files), so records of one rule and
        # hash that start within a second are one job.
        start, end = float(record["starttime"]), float(record["endtime"])
        same = jobs.setdefault((record.get("rule"), record.get("job_hash")), [])
        job = next((j for j in same if abs(j.start - start) < 1.0), None)
        if job is None:
            logs = record.get("log") or []
            job = Job(str(record.get("rule")), start, end, inputs=list(record.get("input") or []),
                      log=logs[0] if logs else None)
            same.append(job)
        job.start = min(job.start, start)
        job.end = max(job.end, end)
        job.outputs.append(output)
    return sorted((j for same in jobs.values() for j in same), key=lambda j: (j.start, j.rule))


# Snakemake names each run's log after its start (local time) and states the cores it was given.
SNAKEMAKE_LOG_SUFFIX = ".snakemake.log"
SNAKEMAKE_LOG_TIME = "%Y-%m-%dT%H%M%S.%f"
PROVIDED_CORES = re.compile(r"^Provided cores: (\d+)", re.MULTILINE)


def run_cores(log_dir: str | Path, first_start: float, tolerance_s: float = 5.0) -> int | None:
    """The cores a run was given: ``Provided cores`` of the latest Snakemake log started at or
    before the run's first job (``first_start``, seconds since the epoch). None when there is no
    such log or it states no cores (a cluster executor's)."""
    log_dir = Path(log_dir)
    started = []
    for path in (log_dir.glob(f"*{SNAKEMAKE_LOG_SUFFIX}") if log_dir.is_dir() else ()):
        try:
            at = datetime.strptime(path.name[:-len(SNAKEMAKE_LOG_SUFFIX)], SNAKEMAKE_LOG_TIME).timestamp()
        except ValueError:
            continue  # not a run log of Snakemake's naming
        if at <= first_start + tolerance_s:
            started.append((at, path))
    if not started:
        return None
    try:
        found = PROVIDED_CORES.search(max(started)[1].read_text(errors="replace"))
    except OSError:
        return None
    return int(found.group(1)) if found else None


def latest_run(jobs: list[Job], session_gap_s: float = 120.0) -> list[Job]:
    """The jobs of the most recent run: those after the last moment when no job had run for
    ``session_gap_s`` (a long job keeps its run going while nothing else starts)."""
    if not jobs:
        return []
    ordered = sorted(jobs, key=lambda j: (j.start, j.rule))
    first, busy_until = 0, ordered[0].end
    for k, job in enumerate(ordered[1:], start=1):
        if job.start > busy_until + session_gap_s:
            first = k  # nothing ran for longer than the gap: an earlier run ended here
        busy_until = max(busy_until, job.end)
    return ordered[first:]


def read_benchmark(path: str | Path) -> dict[str, float] | None:
    """The last row of a Snakemake benchmark file (the latest execution), as numbers."""
    path = Path(path)
    if not path.is_file():
        return None
    with path.open() as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    if not rows:
        return None
    out = {}
    for k, v in rows[-1].items():
        try:
            out[k] = float(v)
        except (TypeError, ValueError):
            pass
    return out


def benchmark_path_for(log: str | None, root: Path) -> Path | None:
    if not log or not log.startswith("results/logs/"):
        return None
    return root / (("results/benchmarks/" + log[len("results/logs/"):]).rsplit(".", 1)[0] + ".tsv")


def critical_path(jobs: list[Job]) -> tuple[float, list[Job]]:
    """Longest chain of dependent jobs by wall time (jobs in start order are a topological order)."""
    producer = {out: k for k, job in enumerate(jobs) for out in job.outputs}
    best = [0.0] * len(jobs)
    previous: list[int | None] = [None] * len(jobs)
    order = sorted(range(len(jobs)), key=lambda k: jobs[k].start)
    for k in order:
        longest, via = 0.0, None
        for path in jobs[k].inputs:
            p = producer.get(path)
            if p is None:  # an input inside a produced folder, or a file from outside
                p = next((producer[o] for o in _parents(path) if o in producer), None)
            if p is not None and p != k and best[p] > longest:
                longest, via = best[p], p
        best[k] = longest + jobs[k].wall_s
        previous[k] = via
    if not jobs:
        return 0.0, []
    end = max(range(len(jobs)), key=lambda k: best[k])
    chain = []
    node: int | None = end
    while node is not None:
        chain.append(jobs[node])
        node = previous[node]
    return best[end], chain[::-1]


def _parents(path: str) -> list[str]:
    parts = path.split("/")
    return ["/".join(parts[:i]) for i in range(len(parts) - 1, 0, -1)]


def idle_core_seconds(jobs: list[Job], cores: int) -> float:
    """Core-seconds of the makespan that no running job had reserved (threads, capped at cores)."""
    events = sorted([(j.start, min(j.threads, cores)) for j in jobs] + [(j.end, -min(j.threads, cores)) for j in jobs])
    idle, busy, last = 0.0, 0, None
    for t, delta in events:
        if last is not None and t > last:
            idle += max(0, cores - busy) * (t - last)
        busy += delta
        last = t
    return idle


def time_table(root: str | Path, threads_by_rule: dict[str, int], mem_mb_by_rule: dict[str, int], cores: int,
               out_tsv: str | Path, out_md: str | Path, out_json: str | Path, out_png: str | Path | None = None,
               metadata_dir: str | Path | None = None, exclude_rules: tuple[str, ...] = ()) -> dict[str, Any]:
    """Write the per-rule time table (TSV and Markdown), the summary (JSON) and a timeline plot."""
    root = Path(root)
    # Excluded rules (the time table itself) are dropped first: a later time-table job alone must
    # not count as the latest run.
    jobs = latest_run([j for j in read_jobs(metadata_dir or root / ".snakemake" / "metadata")
                       if j.rule not in exclude_rules])
    if not jobs:
        raise InputError(metadata_dir or root / ".snakemake" / "metadata", "no finished jobs recorded")
    own = run_cores(root / ".snakemake" / "log", min(j.start for j in jobs))
    cores, cores_from = (own, "the run's Snakemake log") if own else (cores, "the command that built this table")
    for job in jobs:
        job.threads = int(threads_by_rule.get(job.rule, 1))
        bench_path = benchmark_path_for(job.log, root)
        bench = read_benchmark(bench_path) if bench_path else None
        if bench:
            job.cpu_s = bench.get("cpu_time")
            job.max_rss_mb = bench.get("max_rss")
    makespan = max(j.end for j in jobs) - min(j.start for j in jobs)
    path_s, chain = critical_path(jobs)
    rules: dict[str, dict[str, Any]] = {}
    for job in jobs:
        r = rules.setdefault(job.rule, {"rule": job.rule, "jobs": 0, "threads": job.threads, "wall_s": 0.0,
                                        "cpu_s": 0.0, "peak_rss_mb": 0.0, "mem_mb_asked": mem_mb_by_rule.get(job.rule),
                                        "on_critical_path": False})
        r["jobs"] += 1
        r["wall_s"] += job.wall_s
        r["cpu_s"] += job.cpu_s or 0.0
        r["peak_rss_mb"] = max(r["peak_rss_mb"], job.max_rss_mb or 0.0)
    for job in chain:
        rules[job.rule]["on_critical_path"] = True
    table = sorted(rules.values(), key=lambda r: -r["wall_s"])
    cpu_total = sum(j.cpu_s or 0.0 for j in jobs)
    summary = {
        "jobs": len(jobs), "cores": cores, "cores_from": cores_from, "makespan_s": makespan,
        "critical_path_s": path_s,
        "critical_path": [{"rule": j.rule, "wall_s": j.wall_s, "output": j.outputs[0]} for j in chain],
        "idle_core_s_allocated": idle_core_seconds(jobs, cores),
        "idle_core_s_measured": max(0.0, cores * makespan - cpu_total),
        "cpu_s": cpu_total, "core_s_available": cores * makespan, "rules": table,
    }
    with atomic_path(out_tsv) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f, delimiter="\t", lineterminator="\n")
            w.writerow(["rule", "jobs", "threads", "wall_s", "cpu_s", "peak_rss_mb", "mem_mb_asked", "on_critical_path"])
            for r in table:
                w.writerow([r["rule"], r["jobs"], r["threads"], f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}",
                            f"{r['peak_rss_mb']:.0f}", r["mem_mb_asked"], int(r["on_critical_path"])])
    lines = [f"Run of {len(jobs)} jobs on {cores} cores ({cores_from}): makespan {makespan / 60:.1f} min, critical path "
             f"{path_s / 60:.1f} min, CPU {cpu_total / 60:.1f} min of {cores * makespan / 60:.1f} core-min "
             f"(idle: {summary['idle_core_s_measured'] / 60:.1f} core-min measured, "
             f"{summary['idle_core_s_allocated'] / 60:.1f} core-min unreserved).", "",
             "| rule | jobs | threads | wall s (sum) | CPU s (sum) | peak RSS MB | mem_mb asked | critical path |",
             "|---|---|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['rule']} | {r['jobs']} | {r['threads']} | {r['wall_s']:.0f} | {r['cpu_s']:.0f} | "
                     f"{r['peak_rss_mb']:.0f} | {r['mem_mb_asked'] if r['mem_mb_asked'] is not None else ''} | "
                     f"{'yes' if r['on_critical_path'] else ''} |")
    lines += ["", "Critical path: " + " -> ".join(f"{j.rule} ({j.wall_s:.0f} s)" for j in chain)]
    write_text(out_md, "\n".join(lines) + "\n")
    write_json(out_json, summary)
    if out_png is not None:
        _timeline_plot(jobs, chain, cores, out_png)
    return summary


def _timeline_plot(jobs: list[Job], chain: list[Job], cores: int, out_png: str | Path) -> None:
    plt = pyplot()

    t0 = min(j.start for j in jobs)
    on_path = {id(j) for j in chain}
    rules = sorted({j.rule for j in jobs}, key=lambda r: min(j.start for j in jobs if j.rule == r))
    colours = {r: plt.cm.tab20(i % 20) for i, r in enumerate(rules)}
    # Lanes: each job goes to the first row free at its start, so overlap shows as parallel rows.
    rows_end: list[float] = []
    fig, ax = plt.subplots(figsize=(10, 0.35 * max(4, len(jobs) ** 0.5 * 2) + 1.5))
    for job in jobs:
        row = next((k for k, end in enumerate(rows_end) if end <= job.start + 1e-6), None)
        if row is None:
            rows_end.append(job.end)
            row = len(rows_end) - 1
        rows_end[row] = job.end
        ax.barh(row, job.wall_s / 60, left=(job.start - t0) / 60, color=colours[job.rule],
                edgecolor="black" if id(job) in on_path else "none", linewidth=1.2)
    ax.set_xlabel("minutes since the run's first job")
    ax.set_ylabel("concurrent jobs")
    ax.set_title(f"Jobs over time ({cores} cores; black edge = critical path)")
    handles = [plt.Rectangle((0, 0), 1, 1, color=colours[r]) for r in rules]
    ax.legend(handles, rules, fontsize=6, ncol=3, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    save_figure(fig, out_png, dpi=100)
