# Stage "generator": the OASIS-style surroundings generator, trained on source photos + lane masks.


rule train_generator:
    input:
        photos="results/photos/{domain}/photos.parquet",
    output:
        model="results/generator/{domain}/model.pt",
        summary="results/generator/{domain}/train.json",
        samples=directory("results/report/{domain}_generator_training"),
    params:
        made_by=made_by,
        cfg=generator_config(),
        seed=config["generator"]["seed"],
        checkpoints="results/generator/{domain}/checkpoints",
        lib=lib_hash("hdlane.generator.train"),
    log:
        "results/logs/train_generator/{domain}.log",
    benchmark:
        "results/benchmarks/train_generator/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: config["generator"]["threads"]
    resources:
        mem_mb=1250,  # peak 808 MB in the default run, x 1.5
        gpu=0,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/train_generator.py"
