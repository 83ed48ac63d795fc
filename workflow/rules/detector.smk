# Stage "detector": training sets, detector training, inference in each benchmark's own format.


rule training_set:
    input:
        unpack(training_set_inputs),
    output:
        manifest="results/detector/{run}/train.parquet",
        val="results/detector/{run}/val.parquet",
    params:
        made_by=made_by,
        spec=training_set_params,
        lib=lib_hash("hdlane.detector.sets"),
    log:
        "results/logs/training_set/{run}.log",
    benchmark:
        "results/benchmarks/training_set/{run}.tsv"
    threads: 1
    resources:
        mem_mb=500,  # peak 167 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/training_set.py"


rule adaptation_set:
    input:
        root=adaptation_target_root,
    output:
        manifest="results/detector/{run}/adapt.parquet",
    params:
        made_by=made_by,
        kind=adaptation_target_kind,
        lib=lib_hash("hdlane.detector.sets"),
    log:
        "results/logs/adaptation_set/{run}.log",
    benchmark:
        "results/benchmarks/adaptation_set/{run}.tsv"
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/adaptation_set.py"


rule train_detector:
    input:
        unpack(training_crop),
        unpack(pretrained_weights),
        manifest="results/detector/{run}/train.parquet",
        val="results/detector/{run}/val.parquet",
    output:
        model="results/detector/{run}/model.pt",
        summary="results/detector/{run}/train.json",
    params:
        made_by=made_by,
        cfg=detector_config,
        seed=run_seed,
        post=postprocess_config,
        checkpoints="results/detector/{run}/checkpoints",
        loader_workers=config["detector"]["loader_workers"],
        image_cache_gb=config["detector"]["image_cache_gb"],
        lib=lib_hash("hdlane.detector.train", "hdlane.world.horizon"),
    log:
        "results/logs/train_detector/{run}.log",
    benchmark:
        "results/benchmarks/train_detector/{run}.tsv"
    threads: config["detector"]["threads"]
    resources:
        mem_mb=1350,  # peak 899 MB in the default run, x 1.5
        gpu=0,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/train_detector.py"


rule predict:
    input:
        model="results/detector/{run}/model.pt",
        target=target_root,
        crop=target_crop,
    output:
        predictions=directory("results/predictions/{run}/{target}"),
    params:
        made_by=made_by,
        kind=target_kind,
        post=postprocess_config,
        device=config["detector"]["device"],
        lib=lib_hash("hdlane.detector.infer", "hdlane.world.horizon"),
    log:
        "results/logs/predict/{run}_{target}.log",
    benchmark:
        "results/benchmarks/predict/{run}_{target}.tsv"
    threads: config["detector"]["threads"]
    resources:
        mem_mb=750,  # peak 428 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/predict.py"
