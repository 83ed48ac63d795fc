# Stage "world": HD-map tiles, vehicle poses and camera calibration of each domain.


rule world:
    input:
        unpack(world_user_inputs),
    output:
        tiles=directory("results/world/{domain}/tiles"),
        poses="results/world/{domain}/poses.parquet",
        camera="results/world/{domain}/camera.yaml",
    params:
        domain=domain_config,
        tile_size_m=config["tile_size_m"],
        lib=lib_hash("hdlane.world"),
    log:
        "results/logs/world/{domain}.log",
    benchmark:
        "results/benchmarks/world/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=2000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/world.py"
