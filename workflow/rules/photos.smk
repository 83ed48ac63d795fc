# Stage "photos": source photos paired with the masks, and target benchmarks in CULane / TuSimple layout.


rule photos_plan:
    input:
        tiles="results/world/{domain}/tiles",
        poses=poses_of,
        camera="results/world/{domain}/camera.yaml",
    output:
        plan="results/photos/{domain}/plan.parquet",
    params:
        made_by=made_by,
        domain=domain_config,
        mask_spec=lane_selection_spec(),
        lib=lib_hash("hdlane.photos.domain"),
    log:
        "results/logs/photos_plan/{domain}.log",
    benchmark:
        "results/benchmarks/photos_plan/{domain}.tsv"
    priority: source_first
    threads: 1
    resources:
        mem_mb=500,  # peak 230 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/photos_plan.py"


rule photos_chunk:
    input:
        tiles="results/world/{domain}/tiles",
        poses=poses_of,
        camera="results/world/{domain}/camera.yaml",
        plan="results/photos/{domain}/plan.parquet",
    output:
        chunk=directory("results/photos/{domain}/chunk{chunk}"),
    params:
        made_by=made_by,
        domain=domain_config,
        size=photo_size,
        n_chunks=render_chunk_count,
        lib=lib_hash("hdlane.photos.domain"),
    log:
        "results/logs/photos_chunk/{domain}_{chunk}.log",
    benchmark:
        "results/benchmarks/photos_chunk/{domain}_{chunk}.tsv"
    priority: source_first
    threads: 1
    resources:
        mem_mb=750,  # peak 409 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/photos_chunk.py"


rule source_photos:
    input:
        unpack(source_photo_inputs),
        plan="results/photos/{domain}/plan.parquet",
        frames="results/masks/{domain}/frames.parquet",
        camera="results/world/{domain}/camera.yaml",
    output:
        index="results/photos/{domain}/photos.parquet",
    wildcard_constraints:
        domain=MAP_DOMAIN_PATTERN,
    params:
        made_by=made_by,
        photos=lambda wildcards: config["domains"][wildcards.domain]["photos"],
        calibration=calibration_name,
        lib=lib_hash("hdlane.photos.domain"),
    log:
        "results/logs/source_photos/{domain}.log",
    benchmark:
        "results/benchmarks/source_photos/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 191 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/source_photos.py"


rule target_benchmark:
    input:
        plan="results/photos/{domain}/plan.parquet",
        chunks=photo_chunks,
        tiles="results/world/{domain}/tiles",
        poses=poses_of,
        camera="results/world/{domain}/camera.yaml",
    output:
        root=directory("results/targets/{domain}"),
    params:
        made_by=made_by,
        kind=domain_kind,
        mask_spec=lane_selection_spec(),
        lib=lib_hash("hdlane.photos.domain"),
    log:
        "results/logs/target_benchmark/{domain}.log",
    benchmark:
        "results/benchmarks/target_benchmark/{domain}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 223 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/target_benchmark.py"


rule tusimple_conversion:
    input:
        labels=official_tusimple_labels,
    output:
        root=directory("results/datasets/{domain}"),
    wildcard_constraints:
        domain="|".join(OFFICIAL_TUSIMPLE) or "(?!x)x",
    params:
        made_by=made_by,
        root=lambda wildcards: config["domains"][wildcards.domain]["benchmark"]["root"],
        labels=lambda wildcards: config["domains"][wildcards.domain]["benchmark"]["tusimple_labels"],
        lib=lib_hash("hdlane.datasets.tusimple_official"),
    log:
        "results/logs/tusimple_conversion/{domain}.log",
    benchmark:
        "results/benchmarks/tusimple_conversion/{domain}.tsv"
    threads: 1
    resources:
        mem_mb=1000,  # one 1280 x 720 frame at a time; the label lists of the splits
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/tusimple_conversion.py"


rule photos:
    input:
        expand("results/photos/{domain}/photos.parquet", domain=SOURCE_DOMAINS),
        benchmark_outputs(),
        "results/report/contact_sheets",
        expand("results/report/{domain}_sessions.png", domain=SOURCE_DOMAINS),
        "results/report/domain_gap.png",
