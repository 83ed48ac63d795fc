# Stage "masks": lane label masks, lanes.parquet and CULane .lines.txt per frame, in fixed shards.


rule masks_chunk:
    input:
        tiles="results/world/{domain}/tiles",
        poses=poses_of,
        camera="results/world/{domain}/camera.yaml",
    output:
        chunk=directory("results/masks/{domain}/chunk{chunk}"),
    params:
        made_by=made_by,
        spec=mask_spec(),
        n_chunks=N_MASK_CHUNKS,
        lib=lib_hash("hdlane.masks.from_map"),
    log:
        "results/logs/masks_chunk/{domain}_{chunk}.log",
    benchmark:
        "results/benchmarks/masks_chunk/{domain}_{chunk}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 226 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/masks_chunk.py"


rule masks_merge:
    input:
        chunks=mask_chunks,
    output:
        lanes="results/masks/{domain}/lanes.parquet",
        frames="results/masks/{domain}/frames.parquet",
    wildcard_constraints:
        domain=MAP_DOMAIN_PATTERN,
    params:
        made_by=made_by,
        lib=lib_hash("hdlane.masks.from_map"),
    log:
        "results/logs/masks_merge/{domain}.log",
    benchmark:
        "results/benchmarks/masks_merge/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 186 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/masks_merge.py"


rule benchmark_source:
    input:
        root=benchmark_source_root,
    output:
        lanes="results/masks/{domain}/lanes.parquet",
        frames="results/masks/{domain}/frames.parquet",
        masks=directory("results/masks/{domain}/train_split"),
        photos="results/photos/{domain}/photos.parquet",
        photo_dir=directory("results/photos/{domain}/train_split"),
    wildcard_constraints:
        domain=BENCHMARK_SOURCE_PATTERN,
    params:
        made_by=made_by,
        kind=benchmark_source_kind,
        spec=mask_spec(),
        lib=lib_hash("hdlane.masks.from_benchmark", "hdlane.masks.from_map"),
    log:
        "results/logs/benchmark_source/{domain}.log",
    benchmark:
        "results/benchmarks/benchmark_source/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=1000,  # one benchmark image and label at a time
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/benchmark_source.py"


rule masks:
    input:
        expand("results/masks/{domain}/lanes.parquet", domain=SOURCE_DOMAINS),
        expand("results/report/{domain}_lane_statistics.png", domain=SOURCE_DOMAINS),
