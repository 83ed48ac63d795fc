# Helpers shared by the stage files (config validation, library hashes, input functions).
import json
from pathlib import Path

from snakemake.utils import validate

import hdlane
from hdlane.config import check_consistency
from hdlane.core.schema import config_hash
from hdlane.detector import postprocess_config as detector_postprocess_config
from hdlane.detector import pretrained_file
from hdlane.experiments import (benchmark_source_domains, evaluations, experiment_runs, feature_detector_run, image_k,
                                learned_from, map_source_domains, paintings, painting_parts, run_training_config,
                                source_domains, target_domains)
from hdlane.experiments import painting_generator_config as generator_config_of

# Validate before anything reads the config; fills every default from the schema.
validate(config, schema="../schemas/config.schema.yaml")

DOMAINS = sorted(config["domains"])
# HD-map sources have a world, masks and photos; benchmark sources (from_benchmark: Table III as
# the paper ran it) are converted from a target's train split into the same masks and photo files.
SOURCE_DOMAINS = map_source_domains(config)
BENCHMARK_SOURCES = benchmark_source_domains(config)
LEARNED_DOMAINS = source_domains(config)
TARGET_DOMAINS = target_domains(config)
# Targets given as a real dataset root are read, not rendered.
REAL_TARGETS = [d for d in TARGET_DOMAINS if config["domains"][d]["benchmark"]["root"]]
# Real TuSimple roots as TuSimple distributes them: read through a conversion of their JSON labels
# into seg labels and lists (the conversion rule of photos.smk), written apart from the user's root.
OFFICIAL_TUSIMPLE = [d for d in REAL_TARGETS if config["domains"][d]["kind"] == "tusimple"
                     and config["domains"][d]["benchmark"]["layout"] == "official"]
RENDERED_DOMAINS = [d for d in DOMAINS if d not in REAL_TARGETS and d not in BENCHMARK_SOURCES]
# Rule-level wildcard constraints: which rule writes a domain's masks and photo index.
MAP_DOMAIN_PATTERN = "|".join(d for d in DOMAINS if d not in BENCHMARK_SOURCES) or "(?!x)x"
BENCHMARK_SOURCE_PATTERN = "|".join(BENCHMARK_SOURCES) or "(?!x)x"
RENDERED_TARGETS = [d for d in TARGET_DOMAINS if d not in REAL_TARGETS]
# Generators per source domain that a synthetic experiment paints with: "<domain>" for the
# generator config, "<domain>+<variant>" for a generator_variants entry (hdlane.experiments).
PAINTINGS = paintings(config)
# The source masks -> photos -> generator -> synthesis -> image selection chain is the run's
# critical path (the painted-image experiments wait for it); its rules go first when cores are free,
# so the target-trained detectors fill the other core while the generator trains.
CRITICAL_PATH = 1


def source_first(wildcards):
    """Priority of a per-domain job: the source domain's is on the critical path, a target's is
    not (in the default run's time table the generator waited 3 min for the source photo chunks
    while the four target chunks rendered first)."""
    return CRITICAL_PATH if wildcards.domain in LEARNED_DOMAINS else 0


N_MASK_CHUNKS = config["masks"]["n_chunks"]
N_SCENE_CHUNKS = config["surroundings"]["n_chunks"]
KEEP_CANDIDATES = config["surroundings"]["keep_candidates"]  # all: three rules over every PNG; selected: one pass


def lib_hash(*modules):
    """Hash of the library code a rule runs, so library changes rerun exactly those rules."""
    return hdlane.source_hash(*modules)


# Domain keys only the detector reads: editing them must not rerun the world, masks or photos.
DETECTOR_DOMAIN_KEYS = ("cut_top",)


def domain_config(wildcards):
    domain = config["domains"][wildcards.domain]
    return {k: v for k, v in domain.items() if k not in DETECTOR_DOMAIN_KEYS}


def world_user_inputs(wildcards):
    """The user's own files a domain reads (map, poses, calibration), so edits trigger reruns."""
    domain = config["domains"][wildcards.domain]
    inputs = {}
    if domain["map"]["kind"] != "synthetic":
        inputs["map"] = domain["map"]["path"]
    if domain["poses"]["kind"] == "table":
        inputs["poses"] = domain["poses"]["path"]
    if domain["camera"]["kind"] == "file":
        inputs["camera"] = domain["camera"]["path"]
    return inputs


def preselecting(domain):
    return config["domains"][domain]["kind"] == "source" and config["source_preselection"]["n_frames"] is not None


def poses_of(wildcards):
    """The poses every later stage reads: the world's, or their pre-selected subset (source domains
    with source_preselection.n_frames set)."""
    if preselecting(wildcards.domain):
        return f"results/world/{wildcards.domain}/preselected_poses.parquet"
    return f"results/world/{wildcards.domain}/poses.parquet"


def mask_spec():
    """The masks section without the shard count (sharding does not change any mask)."""
    return {k: v for k, v in config["masks"].items() if k != "n_chunks"}


def lane_selection_spec():
    """Only the mask parameters that decide which markings are lanes (target labels are drawn at
    each camera's own resolution, so mask size and thickness do not touch them)."""
    drawing = {"n_chunks", "width", "height", "line_width_px", "n_rows", "row_top", "culane_row_step"}
    return {k: v for k, v in config["masks"].items() if k not in drawing}


def mask_chunks(wildcards):
    return expand(
        "results/masks/{domain}/chunk{chunk}",
        domain=wildcards.domain,
        chunk=range(N_MASK_CHUNKS),
    )


def run_config_hash():
    return config_hash(config)


def photo_chunks(wildcards):
    n = config["domains"][wildcards.domain]["render"]["n_chunks"]
    return expand("results/photos/{domain}/chunk{chunk}", domain=wildcards.domain, chunk=range(n))


def source_photo_inputs(wildcards):
    """The source photos the index is made of: the rendered chunks, or the user's own folder or
    table (an input, so adding or replacing photos reruns the index and what depends on it)."""
    photos = config["domains"][wildcards.domain]["photos"]
    if photos["kind"] == "render":
        return {"chunks": photo_chunks(wildcards)}
    return {"own_photos": photos["path"]}


def calibration_name(wildcards):
    """How errors name the camera a domain's photos must match."""
    camera = config["domains"][wildcards.domain]["camera"]
    if camera["kind"] == "file":
        return f"the calibration {camera['path']}"
    return f"the synthetic camera (domains.{wildcards.domain}.camera.synthetic)"


def photo_size(wildcards):
    """Source photos are rendered at the masks' training resolution, targets at their camera's."""
    if config["domains"][wildcards.domain]["kind"] == "source":
        return [config["masks"]["width"], config["masks"]["height"]]
    return [None, None]


def benchmark_outputs():
    """The assembled (rendered) target benchmarks, one folder per rendered target domain."""
    return expand("results/targets/{domain}", domain=RENDERED_TARGETS)


def target_root_of(domain):
    """A target's benchmark root: the user's dataset (or its conversion), or the rendered one."""
    if domain in OFFICIAL_TUSIMPLE:
        return f"results/datasets/{domain}"
    return config["domains"][domain]["benchmark"]["root"] or f"results/targets/{domain}"


def official_tusimple_labels(wildcards):
    """The label files of an official-layout TuSimple root that its conversion reads."""
    bench = config["domains"][wildcards.domain]["benchmark"]
    names = [*bench["tusimple_labels"]["train"], *bench["tusimple_labels"]["val"], bench["tusimple_labels"]["test"]]
    return [str(Path(bench["root"]) / name) for name in names]


def target_root(wildcards):
    return target_root_of(wildcards.target)


def benchmark_source_root(wildcards):
    """The benchmark root a benchmark source is converted from (its train list is all it reads)."""
    return target_root_of(learned_from(config, wildcards.domain))


def benchmark_source_kind(wildcards):
    return config["domains"][learned_from(config, wildcards.domain)]["kind"]


def render_chunk_count(wildcards):
    return config["domains"][wildcards.domain]["render"]["n_chunks"]


def domain_kind(wildcards):
    return config["domains"][wildcards.domain]["kind"]


def distance_inputs(wildcards):
    """What selection and the structure report read: the stored distance blocks, or (distances
    computed on demand) the eigenlanes and frames they are computed from."""
    if config["structure"]["distances"] == "on_demand":
        return {
            "eigenlanes": f"results/structure/{wildcards.domain}/eigenlanes.parquet",
            "scene_frames": f"results/masks/{wildcards.domain}/frames.parquet",
        }
    return {"blocks": distance_blocks(wildcards)}


def distance_blocks(wildcards):
    return expand(
        "results/structure/{domain}/distance/block{block}.parquet",
        domain=wildcards.domain,
        block=range(config["structure"]["n_blocks"]),
    )


def structure_parameters():
    """What the selection was made from, recorded in the manifest."""
    keys = ("rank", "center", "min_visible_fraction", "kappa")
    return {k: config["structure"][k] for k in keys}


def painting_domain(wildcards):
    """The source domain a painting's generator learns from and paints the scenes of."""
    return painting_parts(wildcards.painting)[0]


def painting_generator_config(wildcards):
    """The whole generator config of a painting: the generator section with its variant's keys, and
    a painter retrain's seed (hdlane.experiments.painting_generator_config)."""
    return generator_config_of(config, wildcards.painting)


def generator_config(wildcards):
    """A painting's generator training config (threads and seed are passed on their own)."""
    return {k: v for k, v in painting_generator_config(wildcards).items() if k not in ("threads", "seed")}


def generator_seed(wildcards):
    """A painting's generator training seed: a painter retrain's, else its variant's, else the
    generator section's (a variant that changes only the seed is a retrain of the same painter)."""
    return painting_generator_config(wildcards)["seed"]


def generator_threads(wildcards):
    """A painting's generator training threads: its variant's, else the generator section's."""
    return painting_generator_config(wildcards)["threads"]


def feature_detector(wildcards):
    """The detector checkpoint whose encoder judges a painting's generator, when its
    lambda_detector_features is on (hdlane.experiments.feature_detector_run); else nothing."""
    run = feature_detector_run(config, wildcards.painting)
    return {} if run is None else {"feature_detector": f"results/detector/{run}/model.pt"}


def painting_generator(wildcards):
    gen = painting_generator_config(wildcards)
    return gen["name"] if gen["condition"] == "lanes" else f"{gen['name']} ({gen['condition']})"


def domain_file(pattern):
    """Input function: a file of the painting's source domain (its photos, scenes, frames)."""

    def file(wildcards):
        return pattern.format(domain=painting_domain(wildcards))

    return file


def scene_chunk_files(pattern):
    """Input function: one file per scene chunk of the wildcard's painting."""

    def files(wildcards):
        return expand(pattern, painting=wildcards.painting, chunk=range(N_SCENE_CHUNKS))

    return files


def selection_chunk_files(wildcards):
    return expand("results/surroundings/{painting}/selected/K{k}/chunk{chunk}.parquet",
                  painting=wildcards.painting, k=wildcards.k, chunk=range(N_SCENE_CHUNKS))


def kept_image_runs(wildcards):
    """The synthetic runs that train on the wildcard's painting, as paint_and_select keeps their
    images: each run's image choice (diverse / random), K_image, seed and scene set."""
    runs = {(r["images"], r["K_image"], r["seed"], r["scenes"]) for r in RUNS
            if r["train"] == "synthetic" and r["painting"] == wildcards.painting}
    return [{"images": i, "K": k, "seed": s, "scenes": sc} for i, k, s, sc in sorted(runs)]


def image_selection_sizes():
    """Every K_image a synthetic experiment with diverse images asks for (selected once per chunk)."""
    ks = {image_k(config, e) for e in config["experiments"].values() if e["train"] == "synthetic" and e["images"] == "diverse"}
    return sorted(ks | {config["surroundings"]["K_image"]})


# The experiment matrix lives in the library (hdlane.experiments), so it is tested without Snakemake.
# Cross-key checks (K_image vs n_candidates, frames vs K_scene, ...) before the first job runs.
check_consistency(config)
RUNS = experiment_runs(config)
RUN_BY_ID = {r["id"]: r for r in RUNS}
EVALUATIONS = evaluations(config, RUNS)


def camera_of(domain):
    """A domain's camera file, or None for a real dataset root (its cut is then the reference one);
    a benchmark source has its benchmark's camera."""
    if domain in BENCHMARK_SOURCES:
        return camera_of(learned_from(config, domain))
    return None if domain in REAL_TARGETS else f"results/world/{domain}/camera.yaml"


def cut_kind(domain):
    """The kind whose reference cut applies to a domain's images without a camera (a benchmark
    source's images are its benchmark's)."""
    return config["domains"][learned_from(config, domain) or domain]["kind"]


def crop_file(domain):
    """A domain's horizon cut, written by crop (world.smk) and read by every stage that crops its images."""
    return f"results/world/{domain}/crop.json"


def crop_inputs(wildcards):
    camera = camera_of(wildcards.domain)
    return {"camera": camera} if camera else {}


def crop_params(wildcards):
    return {"cut_top": config["domains"][wildcards.domain]["cut_top"], "kind": cut_kind(wildcards.domain),
            "horizon_margin": config["detector"]["horizon_margin"]}


def training_set_inputs(wildcards):
    """Training data of a run and the validation split of its own training domain (never a test
    split, never another domain's validation split)."""
    run = RUN_BY_ID[wildcards.run]
    d = run["train_domain"]
    if run["train"] == "source":
        inputs = {"photos": f"results/photos/{d}/photos.parquet", "frames": f"results/masks/{d}/frames.parquet"}
    elif run["train"] == "scene_photos":  # the photos of a scene set: the same manifests the paintings use
        chosen = "selected_scenes" if run["scenes"] == "diverse" else "random_scenes"
        inputs = {"photos": f"results/photos/{d}/photos.parquet", "frames": f"results/masks/{d}/frames.parquet",
                  "scenes": f"results/structure/{d}/{chosen}.parquet"}
    elif run["train"] == "synthetic":
        p = run["painting"]  # scenes are the domain's; candidates and their selection the painting's
        inputs = {"scenes": f"results/surroundings/{d}/scenes.parquet",
                  "candidates": expand("results/surroundings/{p}/candidates/chunk{c}", p=p, c=range(N_SCENE_CHUNKS)),
                  "photos": f"results/photos/{d}/photos.parquet", "frames": f"results/masks/{d}/frames.parquet"}
        if run["images"] == "diverse":  # random images need no selection (and do not rerun with it)
            inputs["selected"] = f"results/surroundings/{p}/selected_images_K{run['K_image']}.parquet"
    else:
        inputs = {"root": target_root_of(d)}
    camera = camera_of(d)
    if camera:
        inputs["camera"] = camera
    return inputs


def source_holdout():
    """The held-out source frames (hdlane.splits.held_out): they validate every source and synthetic
    run, so no training set takes them: not the detectors', the generator's or the scene pools."""
    return {"fraction": config["detector"]["source_val_fraction"], "block": config["detector"]["source_val_block"],
            "seed": config["seed"]}


def training_set_params(wildcards):
    run = RUN_BY_ID[wildcards.run]
    spec = {"train": run["train"], "kind": cut_kind(run["train_domain"]),
            "val_fraction": source_holdout()["fraction"], "val_block": source_holdout()["block"],
            "val_seed": source_holdout()["seed"]}
    if run["train"] == "synthetic":
        spec.update(scenes=run["scenes"], images=run["images"], K_image=run["K_image"], seed=run["seed"])
        if run["with_source_photos"]:
            spec["with_source_photos"] = True
    elif run["train"] == "scene_photos":
        spec["scenes"] = run["scenes"]
    return spec


def adaptation_target_root(wildcards):
    """The target root an adaptation run takes its unlabelled images from."""
    return target_root_of(RUN_BY_ID[wildcards.run]["adapt_target"])


def adaptation_target_kind(wildcards):
    return cut_kind(RUN_BY_ID[wildcards.run]["adapt_target"])


def training_crop(wildcards):
    """The cut of a run's training domain and, for a domain-adaptation run, its target's
    unlabelled images (read with the target's own cut)."""
    run = RUN_BY_ID[wildcards.run]
    inputs = {"crop": crop_file(run["train_domain"])}
    if run["adapt"]:
        inputs.update(adapt=f"results/detector/{wildcards.run}/adapt.parquet",
                      adapt_crop=crop_file(run["adapt_target"]))
    return inputs


def pretrained_weights(wildcards):
    """The ImageNet backbone file a run starts from (detector.pretrained), so replacing it retrains."""
    path = pretrained_file(run_training_config(config, RUN_BY_ID[wildcards.run]))
    return {"pretrained": path} if path else {}


def run_seed(wildcards):
    return RUN_BY_ID[wildcards.run]["seed"]


def detector_config(wildcards):
    """The training config of a run: its detector's options only, with what its experiment sets
    (steps, augmentation, adaptation: hdlane.experiments.run_training_config)."""
    return run_training_config(config, RUN_BY_ID[wildcards.run])


def postprocess_config(wildcards):
    return detector_postprocess_config(config["detector"], RUN_BY_ID[wildcards.run]["detector"])


def target_crop(wildcards):
    return crop_file(wildcards.target)


def evaluation_files():
    return [f"results/evaluation/{e['id']}/{e['target']}.json" for e in EVALUATIONS]


def error_analysis_files():
    return [f"results/report/errors/{e['id']}/{e['target']}.json" for e in EVALUATIONS]


def train_logs():
    return [f"results/detector/{r['id']}/train.json" for r in RUNS]


def target_kind(wildcards):
    return config["domains"][wildcards.target]["kind"]


def evaluation_runs():
    """Run records, in the order of evaluation_files(), passed to the report."""
    keys = ("id", "experiment", "detector", "label", "train", "train_domain", "val_domain", "seed", "painter_seed",
            "painting", "target", "adapt", "adapt_target")
    return [{k: e[k] for k in keys} for e in EVALUATIONS]


def image_selection_files():
    """The image core set of every painting at every K_image an experiment asks for."""
    return [f"results/surroundings/{p}/selected_images_K{k}.parquet" for p in PAINTINGS for k in image_selection_sizes()]


def consistency_run(domain):
    """The run whose detector reads the painted images for the label consistency figure: the first
    that trains detector.name on this domain's source photos alone (None: no such experiment).
    Plain runs only: an augmented or adapted detector has seen more than the source's photos."""
    runs = [r for r in RUNS if r["train"] == "source" and r["train_domain"] == domain
            and r["detector"] == config["detector"]["name"] and not r.get("augment") and not r.get("adapt")]
    return runs[0]["id"] if runs else None


def consistency_inputs(wildcards):
    run = consistency_run(painting_domain(wildcards))
    return {"label_consistency": f"results/surroundings/{wildcards.painting}/label_consistency.json"} if run else {}


def consistency_detector(wildcards):
    domain = painting_domain(wildcards)
    run = consistency_run(domain)
    if run is None:
        raise ValueError(f"no experiment trains {config['detector']['name']} on the source photos of {domain}")
    return {"model": f"results/detector/{run}/model.pt", "val": f"results/detector/{run}/val.parquet"}


def consistency_post(wildcards):
    return detector_postprocess_config(config["detector"], config["detector"]["name"])


def generator_summaries():
    return expand("results/generator/{painting}/train.json", painting=PAINTINGS)


def rule_settings(key, default):
    """Each rule's declared threads / mem_mb, for the time table (callables count as the default)."""
    out = {}
    for r in workflow.rules:
        value = r.resources.get(key)
        try:  # Snakemake >= 9 wraps each resource in a Resource; an expression has no value yet
            value = getattr(value, "value", value)
        except ValueError:  # e.g. "2000 * attempt" from a profile: only known inside a job
            value = None
        out[r.name] = value if isinstance(value, int) and not isinstance(value, bool) else default
    return out


def made_by(wildcards, input):
    """Which rule makes what, so a job that finds a workflow file unreadable names the rule and the
    --forcerun that redoes it (hdlane.core.errors.redo_hint): this job's inputs by path, and every rule's
    output patterns for files reached through an index (a mask PNG inside a chunk folder)."""
    files = {}
    for path in input:
        for r in workflow.rules:
            if r.is_producer(path):
                files[str(path)] = r.name
                break
    return {"files": files, "patterns": output_patterns()}


_OUTPUT_PATTERNS = []


def output_patterns():
    if not _OUTPUT_PATTERNS:
        _OUTPUT_PATTERNS.extend([o.regex().pattern, r.name] for r in workflow.rules for o in r.output)
    return _OUTPUT_PATTERNS
