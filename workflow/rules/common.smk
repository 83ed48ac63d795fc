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
