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
N_MASK_CHUNKS = config["masks"]["n_chunks"]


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
    """The assembled target benchmarks, one folder per target domain."""
    return expand("results/targets/{domain}", domain=TARGET_DOMAINS)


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


def _runs():
    """Every detector to train: one per experiment, training domain and seed."""
    runs = []
    for name in sorted(config["experiments"]):
        exp = config["experiments"][name]
        domains = SOURCE_DOMAINS if exp["train"] == "source" else TARGET_DOMAINS
        for domain in domains:
            for seed in exp["seeds"]:
                runs.append({"id": f"{name}-{domain}-s{seed}", "experiment": name, "train_domain": domain,
                             "seed": seed, "train": exp["train"],
                             "epochs": exp["epochs"] or config["detector"]["epochs"]})
    return runs


RUNS = _runs()
RUN_BY_ID = {r["id"]: r for r in RUNS}
# (run, target) pairs scored: source-trained runs on every target, target-trained runs on their own.
EVALUATIONS = [
    {**r, "target": t} for r in RUNS for t in TARGET_DOMAINS if r["train"] == "source" or r["train_domain"] == t
]


def training_set_inputs(wildcards):
    run = RUN_BY_ID[wildcards.run]
    d = run["train_domain"]
    if run["train"] == "source":
        return {"photos": f"results/photos/{d}/photos.parquet", "frames": f"results/masks/{d}/frames.parquet"}
    return {"root": f"results/targets/{d}"}


def training_set_params(wildcards):
    run = RUN_BY_ID[wildcards.run]
    return {"train": run["train"], "kind": config["domains"][run["train_domain"]]["kind"]}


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
    return [{k: e[k] for k in ("id", "experiment", "train_domain", "seed", "target")} for e in EVALUATIONS]
