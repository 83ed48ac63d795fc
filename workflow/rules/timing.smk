# Stage "timing": where the run's time went (per-rule wall/CPU time and memory, critical path, idle
# cores), from the benchmark files and Snakemake's job records. Runs after everything else.


rule time_table:
    input:
        metrics="results/metrics.json",
    output:
        tsv="results/report/time_table.tsv",
        md=report(
            "results/report/time_table.md",
            caption="../report/time_table.rst",
            category="Run time",
        ),
        json="results/report/time_table.json",
        timeline=report(
            "results/report/timeline.png",
            caption="../report/time_table.rst",
            category="Run time",
        ),
    params:
        made_by=made_by,
        threads=rule_settings("_cores", 1),
        mem_mb=rule_settings("mem_mb", 1000),
        cores=workflow.resource_settings.cores or 1,
        lib=lib_hash("hdlane.report.timing"),
    log:
        "results/logs/time_table/time_table.log",
    localrule: True
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/time_table.py"
