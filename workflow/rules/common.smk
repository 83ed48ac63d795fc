# Helpers shared by the stage files (config validation, library hashes, input functions).
import json

from snakemake.utils import validate

import hdlane
from hdlane.config import config_hash

# Validate before anything reads the config; fills every default from the schema.
validate(config, schema="../schemas/config.schema.yaml")

DOMAINS = sorted(config["domains"])
SOURCE_DOMAINS = [d for d in DOMAINS if config["domains"][d]["kind"] == "source"]
TARGET_DOMAINS = [d for d in DOMAINS if config["domains"][d]["kind"] != "source"]
# Targets given as a real dataset root are read, not rendered.
REAL_TARGETS = [d for d in TARGET_DOMAINS if config["domains"][d]["benchmark"]["root"]]
RENDERED_DOMAINS = [d for d in DOMAINS if d not in REAL_TARGETS]
RENDERED_TARGETS = [d for d in TARGET_DOMAINS if d not in REAL_TARGETS]
N_MASK_CHUNKS = config["masks"]["n_chunks"]
N_SCENE_CHUNKS = config["surroundings"]["n_chunks"]


def lib_hash(*modules):
    """Hash of the library code a rule runs, so library changes rerun exactly those rules."""
    return hdlane.source_hash(*modules)


def domain_config(wildcards):
    return config["domains"][wildcards.domain]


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


def photo_size(wildcards):
    """Source photos are rendered at the masks' training resolution, targets at their camera's."""
    if config["domains"][wildcards.domain]["kind"] == "source":
        return [config["masks"]["width"], config["masks"]["height"]]
    return [None, None]


def benchmark_outputs():
    """The assembled (rendered) target benchmarks, one folder per rendered target domain."""
    return expand("results/targets/{domain}", domain=RENDERED_TARGETS)


def target_root_of(domain):
    """A target's benchmark root: the user's dataset, or the rendered one."""
    return config["domains"][domain]["benchmark"]["root"] or f"results/targets/{domain}"


def target_root(wildcards):
    return target_root_of(wildcards.target)


def render_chunk_count(wildcards):
    return config["domains"][wildcards.domain]["render"]["n_chunks"]


def domain_kind(wildcards):
    return config["domains"][wildcards.domain]["kind"]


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


def generator_config():
    """The generator's training config (threads and seed are passed on their own)."""
    return {k: v for k, v in config["generator"].items() if k not in ("threads", "seed")}


def scene_chunk_files(pattern):
    """Input function: one file per scene chunk of the wildcard's domain."""

    def files(wildcards):
        return expand(pattern, domain=wildcards.domain, chunk=range(N_SCENE_CHUNKS))

    return files


def selection_chunk_files(wildcards):
    return expand("results/surroundings/{domain}/selected/K{k}/chunk{chunk}.parquet", domain=wildcards.domain,
                  k=wildcards.k, chunk=range(N_SCENE_CHUNKS))


def _image_k(exp):
    return exp["K_image"] or config["surroundings"]["K_image"]


def image_selection_sizes():
    """Every K_image a synthetic experiment with diverse images asks for (selected once per chunk)."""
    ks = {_image_k(e) for e in config["experiments"].values() if e["train"] == "synthetic" and e["images"] == "diverse"}
    return sorted(ks | {config["surroundings"]["K_image"]})


def _runs():
    """Every detector to train: one per experiment, training domain and seed."""
    runs = []
    for name in sorted(config["experiments"]):
        exp = config["experiments"][name]
        domains = TARGET_DOMAINS if exp["train"] == "target" else SOURCE_DOMAINS
        for domain in domains:
            for seed in exp["seeds"]:
                runs.append({"id": f"{name}-{domain}-s{seed}", "experiment": name, "train_domain": domain,
                             "seed": seed, "train": exp["train"], "scenes": exp["scenes"], "images": exp["images"],
                             "K_image": _image_k(exp), "epochs": exp["epochs"] or config["detector"]["epochs"]})
    return runs


RUNS = _runs()
RUN_BY_ID = {r["id"]: r for r in RUNS}
# (run, target) pairs scored: source- and synthetic-trained runs on every target, target-trained
# runs on their own.
EVALUATIONS = [
    {**r, "target": t} for r in RUNS for t in TARGET_DOMAINS if r["train"] != "target" or r["train_domain"] == t
]


def training_set_inputs(wildcards):
    run = RUN_BY_ID[wildcards.run]
    d = run["train_domain"]
    if run["train"] == "source":
        return {"photos": f"results/photos/{d}/photos.parquet", "frames": f"results/masks/{d}/frames.parquet"}
    if run["train"] == "synthetic":
        inputs = {"scenes": f"results/surroundings/{d}/scenes.parquet",
                  "candidates": expand("results/surroundings/{d}/candidates/chunk{c}", d=d, c=range(N_SCENE_CHUNKS)),
                  "frames": f"results/masks/{d}/frames.parquet"}
        if run["images"] == "diverse":  # random images need no selection (and do not rerun with it)
            inputs["selected"] = f"results/surroundings/{d}/selected_images_K{run['K_image']}.parquet"
        return inputs
    return {"root": target_root_of(d)}


def training_set_params(wildcards):
    run = RUN_BY_ID[wildcards.run]
    spec = {"train": run["train"], "kind": config["domains"][run["train_domain"]]["kind"]}
    if run["train"] == "synthetic":
        spec.update(scenes=run["scenes"], images=run["images"], K_image=run["K_image"], seed=run["seed"])
    return spec


def run_seed(wildcards):
    return RUN_BY_ID[wildcards.run]["seed"]


def detector_config(wildcards):
    """The training config of a run (the experiment may set its own epochs)."""
    cfg = {k: v for k, v in config["detector"].items() if k not in POSTPROCESS_KEYS + ("threads",)}
    cfg["epochs"] = RUN_BY_ID[wildcards.run]["epochs"]
    return cfg


POSTPROCESS_KEYS = ("existence_threshold", "point_threshold", "blur", "lane_probability", "point_search",
                    "track_window")


def postprocess_config():
    return {k: config["detector"][k] for k in POSTPROCESS_KEYS}


def evaluation_files():
    return [f"results/evaluation/{e['id']}/{e['target']}.json" for e in EVALUATIONS]


def train_logs():
    return [f"results/detector/{r['id']}/train.json" for r in RUNS]


def target_kind(wildcards):
    return config["domains"][wildcards.target]["kind"]


def evaluation_runs():
    """Run records, in the order of evaluation_files(), passed to the report."""
    return [{k: e[k] for k in ("id", "experiment", "train", "train_domain", "seed", "target")} for e in EVALUATIONS]


def surroundings_domains():
    """Source domains that paint surroundings: only when an experiment trains on synthetic images."""
    if any(e["train"] == "synthetic" for e in config["experiments"].values()):
        return SOURCE_DOMAINS
    return []


def generator_summaries():
    return expand("results/generator/{domain}/train.json", domain=surroundings_domains())
