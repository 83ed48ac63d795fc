# Stage "evaluate": each (run, target) scored with the benchmark's own metric, and its error analysis.


rule evaluate:
    input:
        predictions="results/predictions/{run}/{target}",
        target=target_root,
    output:
        result="results/evaluation/{run}/{target}.json",
    params:
        made_by=made_by,
        kind=target_kind,
        lib=lib_hash("hdlane.metrics.evaluate"),
    log:
        "results/logs/evaluate/{run}_{target}.log",
    benchmark:
        "results/benchmarks/evaluate/{run}_{target}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 89 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/evaluate.py"


rule error_analysis:
    input:
        predictions="results/predictions/{run}/{target}",
        target=target_root,
    output:
        summary="results/report/errors/{run}/{target}.json",
        plot=report("results/report/errors/{run}/{target}.png", caption="../report/errors.rst", category="Errors"),
        sheet=report("results/report/errors/{run}/{target}_frames.png", caption="../report/errors.rst",
                     category="Errors"),
    params:
        made_by=made_by,
        kind=target_kind,
        lib=lib_hash("hdlane.report.error_analysis"),
    log:
        "results/logs/error_analysis/{run}_{target}.log",
    benchmark:
        "results/benchmarks/error_analysis/{run}_{target}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 139 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/error_analysis.py"
