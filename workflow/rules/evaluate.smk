# Stage "evaluate": each (run, target) scored with the benchmark's own metric.


rule evaluate:
    input:
        predictions="results/predictions/{run}/{target}",
        target=target_root,
    output:
        result="results/evaluation/{run}/{target}.json",
    params:
        kind=target_kind,
        lib=lib_hash("hdlane.evaluate"),
    log:
        "results/logs/evaluate/{run}_{target}.log",
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/evaluate.py"
