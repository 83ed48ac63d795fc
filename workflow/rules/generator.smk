# Stage "generator": the surroundings generators (OASIS, pix2pixHD), trained on source photos + lane
# masks, one per painting: the domain's own ("source") and each generator variant ("source+attributes").


rule train_generator:
    input:
        unpack(feature_detector),
        photos=domain_file("results/photos/{domain}/photos.parquet"),
    output:
        model="results/generator/{painting}/model.pt",
        summary="results/generator/{painting}/train.json",
        samples=directory("results/report/{painting}_generator_training"),
    params:
        made_by=made_by,
        cfg=generator_config,
        seed=generator_seed,
        checkpoints="results/generator/{painting}/checkpoints",
        holdout=source_holdout(),
        lib=lib_hash("hdlane.generator.train"),
    log:
        "results/logs/train_generator/{painting}.log",
    benchmark:
        "results/benchmarks/train_generator/{painting}.tsv"
    priority: CRITICAL_PATH
    threads: generator_threads
    resources:
        mem_mb=1250,  # peak 808 MB in the default run, x 1.5
        gpu=0,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/train_generator.py"
