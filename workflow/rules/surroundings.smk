# Stage "surroundings": candidate images per selected scene (sharded), pairwise MS-SSIM, the diverse
# image core set per scene, and the generator's quality report. keep_candidates: all runs the three
# rules synthesize -> image_similarity -> select_images_chunk over PNGs of every candidate; selected
# runs paint_and_select, one pass per chunk that writes the same tables and only the kept images. Scenes are the source domain's; all
# that a generator paints is per painting ("source", "source+attributes": common.smk PAINTINGS).


rule select_random_scenes:
    input:
        unpack(distance_inputs),
        all_frames="results/masks/{domain}/frames.parquet",
    output:
        manifest="results/structure/{domain}/random_scenes.parquet",
        csv="results/structure/{domain}/random_scenes.csv",
    params:
        made_by=made_by,
        k=config["structure"]["K_scene"],
        method="random",
        seed=config["structure"]["seed"],
        kappa=config["structure"]["kappa"],
        parameters=structure_parameters(),
        holdout=source_holdout(),
        lib=lib_hash("hdlane.structure.scene_set"),
    log:
        "results/logs/select_random_scenes/{domain}.log",
    benchmark:
        "results/benchmarks/select_random_scenes/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,  # peak 121 MB in the default run, x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/select_scenes.py"


rule surroundings_scenes:
    input:
        diverse="results/structure/{domain}/selected_scenes.parquet",
        random="results/structure/{domain}/random_scenes.parquet",
        photos="results/photos/{domain}/photos.parquet",
    output:
        scenes="results/surroundings/{domain}/scenes.parquet",
    params:
        made_by=made_by,
        n_chunks=N_SCENE_CHUNKS,
        lib=lib_hash("hdlane.surroundings.diversity"),
    log:
        "results/logs/surroundings_scenes/{domain}.log",
    benchmark:
        "results/benchmarks/surroundings_scenes/{domain}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/surroundings_scenes.py"


if KEEP_CANDIDATES == "all":

    rule synthesize:
        input:
            model="results/generator/{painting}/model.pt",
            scenes=domain_file("results/surroundings/{domain}/scenes.parquet"),
        output:
            images=directory("results/surroundings/{painting}/candidates/chunk{chunk}"),
        params:
            made_by=made_by,
            n_candidates=config["surroundings"]["n_candidates"],
            seed=config["surroundings"]["seed"],
            device=config["generator"]["device"],
            lib=lib_hash("hdlane.generator.synthesize"),
        log:
            "results/logs/synthesize/{painting}_{chunk}.log",
        benchmark:
            "results/benchmarks/synthesize/{painting}_{chunk}.tsv"
        priority: CRITICAL_PATH
        threads: 1
        resources:
            mem_mb=1000,  # peak 650 MB in the default run (384 x 128 paintings), x 1.5
            gpu=0,
        conda:
            "../../envs/hdlane.yaml"
        script:
            "../scripts/synthesize.py"


    rule image_similarity:
        input:
            images="results/surroundings/{painting}/candidates/chunk{chunk}",
        output:
            similarity="results/surroundings/{painting}/similarity/chunk{chunk}.parquet",
        params:
            made_by=made_by,
            analysis_height=config["surroundings"]["analysis_height"],
            device=config["surroundings"]["device"],
            lib=lib_hash("hdlane.surroundings.diversity"),
        log:
            "results/logs/image_similarity/{painting}_{chunk}.log",
        benchmark:
            "results/benchmarks/image_similarity/{painting}_{chunk}.tsv"
        priority: CRITICAL_PATH
        threads: 1
        resources:
            mem_mb=1650,  # peak 1079 MB in the default run (384 x 128 paintings), x 1.5
        conda:
            "../../envs/hdlane.yaml"
        script:
            "../scripts/image_similarity.py"


    rule select_images_chunk:
        input:
            similarity="results/surroundings/{painting}/similarity/chunk{chunk}.parquet",
        output:
            selected="results/surroundings/{painting}/selected/K{k}/chunk{chunk}.parquet",
        params:
            made_by=made_by,
            method=config["surroundings"]["method"],
            seed=config["surroundings"]["seed"],
            lib=lib_hash("hdlane.surroundings.diversity"),
        log:
            "results/logs/select_images_chunk/{painting}_K{k}_{chunk}.log",
        benchmark:
            "results/benchmarks/select_images_chunk/{painting}_K{k}_{chunk}.tsv"
        priority: CRITICAL_PATH
        threads: 1
        resources:
            mem_mb=500,
        conda:
            "../../envs/hdlane.yaml"
        script:
            "../scripts/select_images_chunk.py"

else:

    rule paint_and_select:
        input:
            model="results/generator/{painting}/model.pt",
            scenes=domain_file("results/surroundings/{domain}/scenes.parquet"),
        output:
            images=directory("results/surroundings/{painting}/candidates/chunk{chunk}"),
            similarity="results/surroundings/{painting}/similarity/chunk{chunk}.parquet",
            selected=expand(
                "results/surroundings/{{painting}}/selected/K{k}/chunk{{chunk}}.parquet",
                k=image_selection_sizes(),
            ),
        params:
            made_by=made_by,
            n_candidates=config["surroundings"]["n_candidates"],
            seed=config["surroundings"]["seed"],
            ks=image_selection_sizes(),
            method=config["surroundings"]["method"],
            runs=kept_image_runs,
            keep_all_scenes=config["surroundings"]["keep_all_scenes"],
            analysis_height=config["surroundings"]["analysis_height"],
            device=config["generator"]["device"],
            ms_ssim_device=config["surroundings"]["device"],
            lib=lib_hash("hdlane.surroundings.selected_only"),
        log:
            "results/logs/paint_and_select/{painting}_{chunk}.log",
        benchmark:
            "results/benchmarks/paint_and_select/{painting}_{chunk}.tsv"
        priority: CRITICAL_PATH
        threads: 1
        resources:
            mem_mb=2000,
            gpu=0,
        conda:
            "../../envs/hdlane.yaml"
        script:
            "../scripts/paint_and_select.py"


rule select_images_merge:
    input:
        parts=selection_chunk_files,
    output:
        manifest="results/surroundings/{painting}/selected_images_K{k}.parquet",
    params:
        made_by=made_by,
        lib=lib_hash("hdlane.surroundings.diversity"),
    log:
        "results/logs/select_images_merge/{painting}_K{k}.log",
    benchmark:
        "results/benchmarks/select_images_merge/{painting}_K{k}.tsv"
    priority: CRITICAL_PATH
    threads: 1
    resources:
        mem_mb=500,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/select_images_merge.py"


rule image_selection:
    input:
        image_selection_files(),


rule label_consistency:
    input:
        unpack(consistency_detector),
        scenes=domain_file("results/surroundings/{domain}/scenes.parquet"),
        candidates=scene_chunk_files("results/surroundings/{painting}/candidates/chunk{chunk}"),
        frames=domain_file("results/masks/{domain}/frames.parquet"),
        crop=domain_file("results/world/{domain}/crop.json"),
    output:
        stats="results/surroundings/{painting}/label_consistency.json",
        sheet=report(
            "results/report/{painting}_label_consistency.png",
            caption="../report/label_consistency.rst",
            category="Surroundings",
        ),
    params:
        made_by=made_by,
        run=lambda wildcards: consistency_run(painting_domain(wildcards)),
        post=consistency_post,
        candidates_per_scene=config["surroundings"]["consistency_candidates"],
        device=config["detector"]["device"],
        lib=lib_hash("hdlane.surroundings.label_consistency", "hdlane.detector.infer", "hdlane.world.horizon"),
    log:
        "results/logs/label_consistency/{painting}.log",
    benchmark:
        "results/benchmarks/label_consistency/{painting}.tsv"
    threads: config["detector"]["threads"]
    resources:
        mem_mb=1000,
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/label_consistency.py"


rule surroundings_report:
    input:
        unpack(consistency_inputs),
        scenes=domain_file("results/surroundings/{domain}/scenes.parquet"),
        images=scene_chunk_files("results/surroundings/{painting}/candidates/chunk{chunk}"),
        similarity=scene_chunk_files("results/surroundings/{painting}/similarity/chunk{chunk}.parquet"),
        photos=domain_file("results/photos/{domain}/photos.parquet"),
    output:
        grid=report(
            "results/report/{painting}_generated_samples.png",
            caption="../report/surroundings.rst",
            category="Surroundings",
        ),
        stats="results/report/{painting}_surroundings.json",
    params:
        made_by=made_by,
        generator=painting_generator,
        lib=lib_hash("hdlane.surroundings.diversity"),
    log:
        "results/logs/surroundings_report/{painting}.log",
    benchmark:
        "results/benchmarks/surroundings_report/{painting}.tsv"
    threads: 1
    resources:
        mem_mb=800,  # peak 526 MB in the default run (384 x 128 paintings), x 1.5
    conda:
        "../../envs/hdlane.yaml"
    script:
        "../scripts/surroundings_report.py"
