# Stage "report": lane statistics plots and results/metrics.json.


rule lane_statistics:
    input:
        lanes="results/masks/{domain}/lanes.parquet",
        frames="results/masks/{domain}/frames.parquet",
    output:
        plot=report(
            "results/report/{domain}_lane_statistics.png",
            caption="../report/lane_statistics.rst",
            category="Lane masks",
            labels={"domain": "{domain}"},
        ),
        stats="results/report/{domain}_lane_statistics.json",
    params:
        bins=config["report"]["curvature_bins"],
        lib=lib_hash("hdlane.report"),
    log:
        "results/logs/lane_statistics/{domain}.log",
    threads: 1
    resources:
        mem_mb=1000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/lane_statistics.py"


rule metrics:
    input:
        stats=expand("results/report/{domain}_lane_statistics.json", domain=DOMAINS),
    output:
        metrics="results/metrics.json",
    params:
        domains=DOMAINS,
        config_hash=run_config_hash(),
        seed=config["seed"],
        lib=lib_hash("hdlane.report"),
    log:
        "results/logs/metrics/metrics.log",
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/metrics.py"
