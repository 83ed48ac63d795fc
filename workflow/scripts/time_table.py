import sys

sys.stderr = sys.stdout = open(snakemake.log[0], "w", buffering=1)

from hdlane.core.errors import explain_failures

explain_failures(snakemake.params.made_by)

from hdlane.report.timing import time_table

summary = time_table(".", snakemake.params.threads, snakemake.params.mem_mb, snakemake.params.cores,
                     snakemake.output.tsv, snakemake.output.md, snakemake.output.json, snakemake.output.timeline,
                     exclude_rules=("time_table", "all"))
print(f"{summary['jobs']} jobs, makespan {summary['makespan_s']:.0f} s, critical path {summary['critical_path_s']:.0f} s")
