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
        made_by=made_by,
        bins=config["report"]["curvature_bins"],
        lib=lib_hash("hdlane.report.lane_statistics"),
    log:
        "results/logs/lane_statistics/{domain}.log",
    benchmark:
        "results/benchmarks/lane_statistics/{domain}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 180 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/lane_statistics.py"


rule source_sessions:
    input:
        photos="results/photos/{domain}/photos.parquet",
        frames="results/masks/{domain}/frames.parquet",
        lanes="results/masks/{domain}/lanes.parquet",
    output:
        plot=report(
            "results/report/{domain}_sessions.png",
            caption="../report/sessions.rst",
            category="Photos",
            labels={"domain": "{domain}"},
        ),
        summary="results/report/{domain}_sessions.json",
    params:
        made_by=made_by,
        lib=lib_hash("hdlane.report.sheets"),
    log:
        "results/logs/source_sessions/{domain}.log",
    benchmark:
        "results/benchmarks/source_sessions/{domain}.tsv"
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/source_sessions.py"


rule metrics:
    input:
        stats=expand("results/report/{domain}_lane_statistics.json", domain=SOURCE_DOMAINS),
        sessions=expand("results/report/{domain}_sessions.json", domain=SOURCE_DOMAINS),
        gap="results/report/domain_gap.json",
        sheets="results/report/contact_sheets",
        selection=expand("results/report/{domain}_selection.json", domain=SOURCE_DOMAINS),
        scenes=expand("results/structure/{domain}/selected_scenes.parquet", domain=SOURCE_DOMAINS),
        evaluations=evaluation_files(),
        errors=error_analysis_files(),
        train_logs=train_logs(),
        generator=generator_summaries(),
        surroundings=expand("results/report/{painting}_surroundings.json", painting=PAINTINGS),
    output:
        metrics="results/metrics.json",
        tables=report("results/report/tables.md", caption="../report/tables.rst", category="Results"),
        fig4=report("results/report/fig4_selection_size.png", caption="../report/fig4.rst", category="Results"),
    params:
        made_by=made_by,
        domains=SOURCE_DOMAINS,
        config_hash=run_config_hash(),
        seed=config["seed"],
        runs=evaluation_runs(),
        run_ids=[r["id"] for r in RUNS],
        selection_ablation=config["report"]["selection_ablation"],
        table3=config["report"]["table3"],
        fig4=config["report"]["fig4"],
        paintings=PAINTINGS,
        lib=lib_hash("hdlane.report.metrics_file"),
    log:
        "results/logs/metrics/metrics.log",
    benchmark:
        "results/benchmarks/metrics/metrics.tsv"
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/metrics.py"


rule contact_sheets:
    input:
        plans=expand("results/photos/{domain}/plan.parquet", domain=RENDERED_DOMAINS),
        source_index=expand("results/photos/{domain}/photos.parquet", domain=SOURCE_DOMAINS),
        targets=benchmark_outputs(),
    output:
        sheets=report(
            directory("results/report/contact_sheets"),
            patterns=["{sheet}.png"],
            caption="../report/contact_sheets.rst",
            category="Photos",
        ),
    params:
        made_by=made_by,
        domains=RENDERED_DOMAINS,
        kinds=[config["domains"][d]["kind"] for d in RENDERED_DOMAINS],
        lib=lib_hash("hdlane.report.sheets"),
    log:
        "results/logs/contact_sheets/contact_sheets.log",
    benchmark:
        "results/benchmarks/contact_sheets/contact_sheets.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 211 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/contact_sheets.py"


rule domain_gap:
    input:
        plans=expand("results/photos/{domain}/plan.parquet", domain=RENDERED_DOMAINS),
        source_index=expand("results/photos/{domain}/photos.parquet", domain=SOURCE_DOMAINS),
        targets=benchmark_outputs(),
        cameras=expand("results/world/{domain}/camera.yaml", domain=RENDERED_DOMAINS),
        lanes=expand("results/masks/{domain}/lanes.parquet", domain=SOURCE_DOMAINS),
        frames=expand("results/masks/{domain}/frames.parquet", domain=SOURCE_DOMAINS),
    output:
        plot=report(
            "results/report/domain_gap.png",
            caption="../report/domain_gap.rst",
            category="Photos",
        ),
        stats="results/report/domain_gap.json",
    params:
        made_by=made_by,
        domains=RENDERED_DOMAINS,
        kinds=[config["domains"][d]["kind"] for d in RENDERED_DOMAINS],
        lib=lib_hash("hdlane.report.domain_gap"),
    log:
        "results/logs/domain_gap/domain_gap.log",
    benchmark:
        "results/benchmarks/domain_gap/domain_gap.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 260 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/domain_gap.py"
