# Stage "world": HD-map tiles, vehicle poses and camera calibration of each domain.


rule world:
    input:
        unpack(world_user_inputs),
    output:
        tiles=directory("results/world/{domain}/tiles"),
        poses="results/world/{domain}/poses.parquet",
        camera="results/world/{domain}/camera.yaml",
    params:
        made_by=made_by,
        domain=domain_config,
        tile_size_m=config["tile_size_m"],
        lib=lib_hash("hdlane.world.build"),
    log:
        "results/logs/world/{domain}.log",
    benchmark:
        "results/benchmarks/world/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 150 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/world.py"


rule preselect_poses:
    input:
        tiles="results/world/{domain}/tiles",
        poses="results/world/{domain}/poses.parquet",
        camera="results/world/{domain}/camera.yaml",
    output:
        poses="results/world/{domain}/preselected_poses.parquet",
        summary="results/report/{domain}_preselection.json",
    params:
        made_by=made_by,
        preselection=config["source_preselection"],
        drawing=mask_spec(),
        structure={k: config["structure"][k] for k in ("rank", "center", "min_visible_fraction", "kappa", "seed")},
        lib=lib_hash("hdlane.world.preselection"),
    log:
        "results/logs/preselect_poses/{domain}.log",
    benchmark:
        "results/benchmarks/preselect_poses/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: config["source_preselection"]["workers"]
    resources:
        mem_mb=4000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/preselect_poses.py"


rule crop:
    input:
        unpack(crop_inputs),
    output:
        crop="results/world/{domain}/crop.json",
    params:
        made_by=made_by,
        spec=crop_params,
        lib=lib_hash("hdlane.world.horizon"),
    log:
        "results/logs/crop/{domain}.log",
    threads: 1
    resources:
        mem_mb=200,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/crop.py"
