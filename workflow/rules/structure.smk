# Stage "structure": eigenlane basis, scene-distance blocks (eq. 5), diverse core set of masks.


rule eigenlanes:
    input:
        lanes="results/masks/{domain}/lanes.parquet",
    output:
        eigenlanes="results/structure/{domain}/eigenlanes.parquet",
    params:
        made_by=made_by,
        rank=config["structure"]["rank"],
        center=config["structure"]["center"],
        min_visible_fraction=config["structure"]["min_visible_fraction"],
        lib=lib_hash("hdlane.structure.eigenlanes"),
    log:
        "results/logs/eigenlanes/{domain}.log",
    benchmark:
        "results/benchmarks/eigenlanes/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 152 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/eigenlanes.py"


rule scene_distance_block:
    input:
        eigenlanes="results/structure/{domain}/eigenlanes.parquet",
        frames="results/masks/{domain}/frames.parquet",
    output:
        block="results/structure/{domain}/distance/block{block}.parquet",
    params:
        made_by=made_by,
        kappa=config["structure"]["kappa"],
        n_blocks=config["structure"]["n_blocks"],
        seed=config["structure"]["seed"],
        lib=lib_hash("hdlane.structure.distance"),
    log:
        "results/logs/scene_distance_block/{domain}_{block}.log",
    benchmark:
        "results/benchmarks/scene_distance_block/{domain}_{block}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 146 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/scene_distance_block.py"


rule select_scenes:
    input:
        unpack(distance_inputs),
        all_frames="results/masks/{domain}/frames.parquet",
    output:
        manifest="results/structure/{domain}/selected_scenes.parquet",
        csv="results/structure/{domain}/selected_scenes.csv",
    params:
        made_by=made_by,
        k=config["structure"]["K_scene"],
        method=config["structure"]["method"],
        seed=config["structure"]["seed"],
        kappa=config["structure"]["kappa"],
        parameters=structure_parameters(),
        holdout=source_holdout(),
        lib=lib_hash("hdlane.structure.scene_set"),
    log:
        "results/logs/select_scenes/{domain}.log",
    benchmark:
        "results/benchmarks/select_scenes/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: config["structure"]["workers"] if config["structure"]["distances"] == "on_demand" else 1
    resources:
        mem_mb=500,  # peak 130 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/select_scenes.py"


rule structure_report:
    input:
        unpack(distance_inputs),
        manifest="results/structure/{domain}/selected_scenes.parquet",
        lanes="results/masks/{domain}/lanes.parquet",
        frames="results/masks/{domain}/frames.parquet",
    output:
        objective=report(
            "results/report/{domain}_selection_objective.png",
            caption="../report/selection.rst",
            category="Lane structures",
        ),
        histograms=report(
            "results/report/{domain}_selected_lane_statistics.png",
            caption="../report/selection.rst",
            category="Lane structures",
        ),
        grid=report(
            "results/report/{domain}_selected_masks.png",
            caption="../report/selected_masks.rst",
            category="Lane structures",
        ),
        stats="results/report/{domain}_selection.json",
    params:
        made_by=made_by,
        kappa=config["structure"]["kappa"],
        seed=config["structure"]["seed"],
        lib=lib_hash("hdlane.structure.scene_set"),
    log:
        "results/logs/structure_report/{domain}.log",
    benchmark:
        "results/benchmarks/structure_report/{domain}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 203 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/structure_report.py"


rule structure:
    input:
        expand("results/structure/{domain}/selected_scenes.parquet", domain=LEARNED_DOMAINS),
        expand("results/report/{domain}_selection_objective.png", domain=LEARNED_DOMAINS),
