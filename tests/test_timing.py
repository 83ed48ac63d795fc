"""The run's time table: job records and benchmark files -> per-rule sums, critical path, idle cores."""

import base64
import json
from datetime import datetime

import pytest

from hdlane.core.errors import InputError
from hdlane.report.timing import critical_path, idle_core_seconds, latest_run, read_jobs, run_cores, time_table


def _record(root, output, rule, start, end, inputs=(), log=None, cpu=None, rss=None, extra_outputs=()):
    meta = root / ".snakemake" / "metadata"
    meta.mkdir(parents=True, exist_ok=True)
    log = log or f"results/logs/{rule}/{output.split('/')[-1]}.log"
    for k, out in enumerate((output, *extra_outputs)):  # Snakemake: one record per output, starts µs apart
        name = base64.b64encode(out.encode()).decode()
        (meta / name).write_text(json.dumps({"rule": rule, "input": list(inputs), "log": [log],
                                             "starttime": start + 1e-6 * k, "endtime": end,
                                             "job_hash": hash((rule, output)), "incomplete": False}))
    if cpu is not None:
        bench = root / ("results/benchmarks/" + log[len("results/logs/"):]).replace(".log", ".tsv")
        bench.parent.mkdir(parents=True, exist_ok=True)
        bench.write_text("s\th:m:s\tmax_rss\tcpu_time\n" f"{end - start}\t0:00:00\t{rss}\t{cpu}\n")


@pytest.fixture
def run(tmp_path):
    # a (10 s) -> b (30 s) -> c (5 s); d (50 s) beside them, reading a's output; an old job from a
    # previous run an hour earlier.
    _record(tmp_path, "results/old.txt", "old", -3600, -3590)
    _record(tmp_path, "results/a.txt", "a", 0, 10, cpu=10, rss=100, extra_outputs=("results/a.json", "results/a_dir"))
    _record(tmp_path, "results/b/part0", "b", 10, 40, ["results/a.txt"], log="results/logs/b/0.log", cpu=25, rss=300)
    _record(tmp_path, "results/c.txt", "c", 40, 45, ["results/b/part0/file.png"], cpu=5, rss=50)
    _record(tmp_path, "results/d.txt", "d", 10, 60, ["results/a.txt"], cpu=45, rss=900)
    return tmp_path


def test_latest_run_drops_jobs_of_an_earlier_run(run):
    jobs = latest_run(read_jobs(run / ".snakemake" / "metadata"))
    assert sorted(j.rule for j in jobs) == ["a", "b", "c", "d"]


def test_outputs_stamped_a_moment_apart_are_one_job(tmp_path):
    # Seen in a default run: the generator's folder output was stamped 2 ms after its files,
    # which made two generator jobs (and a third concurrent job on a 2-core timeline).
    meta = tmp_path / ".snakemake" / "metadata"
    meta.mkdir(parents=True)
    for k, (out, end) in enumerate((("results/g/model.pt", 100.0), ("results/g/train.json", 100.0),
                                    ("results/report/g_training", 100.002))):
        (meta / base64.b64encode(out.encode()).decode()).write_text(json.dumps(
            {"rule": "train_generator", "input": [], "log": ["results/logs/g.log"], "starttime": 10.0 + 1e-4 * k,
             "endtime": end, "job_hash": 42, "incomplete": False}))
    jobs = read_jobs(meta)
    assert len(jobs) == 1 and len(jobs[0].outputs) == 3 and jobs[0].end == pytest.approx(100.002)


def test_a_long_job_keeps_its_run_together_while_nothing_else_starts():
    from hdlane.report.timing import Job

    # Seen in a default run: a 12-minute training job alone at the end; the jobs that started
    # after it had long finished when it ended, and the next jobs waited for it. All one run.
    jobs = [Job("early", 0, 30), Job("train", 20, 740), Job("beside", 100, 110), Job("after", 741, 760),
            Job("last", 760, 770), Job("previous run", -4000, -3900)]
    assert sorted(j.rule for j in latest_run(jobs)) == ["after", "beside", "early", "last", "train"]


def test_critical_path_follows_the_longest_dependent_chain(run):
    jobs = latest_run(read_jobs(run / ".snakemake" / "metadata"))
    length, chain = critical_path(jobs)
    # a -> d (60 s) beats a -> b -> c (45 s); c's input inside b's output folder still links them.
    assert length == pytest.approx(60) and [j.rule for j in chain] == ["a", "d"]
    c = next(j for j in jobs if j.rule == "c")
    assert critical_path([j for j in jobs if j.rule != "d"])[1][-1] is c


def test_idle_core_time_counts_unreserved_cores():
    from hdlane.report.timing import Job

    # 2 cores; a 1-thread job 0-10 s alone, then two 1-thread jobs 10-20 s, then one 2-thread job 20-30 s.
    jobs = [Job("x", 0, 10), Job("y", 10, 20), Job("z", 10, 20), Job("w", 20, 30, threads=2)]
    assert idle_core_seconds(jobs, 2) == pytest.approx(10)
    jobs[3].threads = 4  # more threads than cores reserve all cores, not more
    assert idle_core_seconds(jobs, 2) == pytest.approx(10)


def test_time_table_sums_shards_and_reports_memory_and_idle_time(run, tmp_path):
    _record(run, "results/b/part1", "b", 12, 38, ["results/a.txt"], log="results/logs/b/1.log", cpu=20, rss=400)
    out = tmp_path / "out"
    summary = time_table(run, {"b": 1, "d": 1}, {"b": 2000}, 2, out / "t.tsv", out / "t.md", out / "t.json",
                         out / "t.png")
    rules = {r["rule"]: r for r in summary["rules"]}
    assert rules["b"]["jobs"] == 2 and rules["b"]["wall_s"] == pytest.approx(56)
    assert rules["b"]["cpu_s"] == pytest.approx(45) and rules["b"]["peak_rss_mb"] == 400
    assert rules["b"]["mem_mb_asked"] == 2000 and rules["d"]["on_critical_path"]
    assert summary["makespan_s"] == pytest.approx(60)
    assert summary["idle_core_s_measured"] == pytest.approx(2 * 60 - (10 + 25 + 20 + 5 + 45))
    assert "| b | 2 | 1 | 56 |" in (out / "t.md").read_text()
    assert (out / "t.png").stat().st_size > 1000


def _snakemake_log(root, started, text):
    logs = root / ".snakemake" / "log"
    logs.mkdir(parents=True, exist_ok=True)
    (logs / (datetime.fromtimestamp(started).strftime("%Y-%m-%dT%H%M%S.%f") + ".snakemake.log")).write_text(text)


def test_the_cores_are_the_runs_own_not_the_table_commands(run, tmp_path):
    """A table built with --cores 1 after a 2-core run describes the 2-core run: its cores come
    from the Snakemake log that started the run's first job, not from a later log."""
    _snakemake_log(run, -7200, "Provided cores: 8\n")  # an earlier run's
    _snakemake_log(run, -3, "Building DAG of jobs...\nProvided cores: 2\nRules claiming more threads...\n")
    _snakemake_log(run, 100, "Provided cores: 1 (use --cores to define parallelism)\n")  # the table's own
    assert run_cores(run / ".snakemake" / "log", 0.0) == 2
    out = tmp_path / "out"
    summary = time_table(run, {}, {}, 1, out / "t.tsv", out / "t.md", out / "t.json")
    assert summary["cores"] == 2 and summary["cores_from"] == "the run's Snakemake log"
    assert summary["core_s_available"] == pytest.approx(2 * 60)
    assert (out / "t.md").read_text().startswith("Run of 4 jobs on 2 cores (the run's Snakemake log)")
    # no log (or none that states its cores, as a cluster executor's): the command's cores
    assert run_cores(tmp_path / "nowhere", 0.0) is None
    (run / ".snakemake" / "log" / "notes.snakemake.log").write_text("Provided cores: 64\n")  # not Snakemake's name
    for log in (run / ".snakemake" / "log").glob("*T*.snakemake.log"):
        log.write_text("Provided remote nodes: 4\n")
    summary = time_table(run, {}, {}, 3, out / "t.tsv", out / "t.md", out / "t.json")
    assert summary["cores"] == 3 and summary["cores_from"] == "the command that built this table"


def test_no_records_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="no Snakemake job records"):
        time_table(tmp_path, {}, {}, 2, tmp_path / "a", tmp_path / "b", tmp_path / "c")
