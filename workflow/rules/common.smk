# Helpers shared by the stage files (config validation, library hashes, input functions).
import json

from snakemake.utils import validate

import hdlane
from hdlane.config import config_hash

# Validate before anything reads the config; fills every default from the schema.
validate(config, schema="../schemas/config.schema.yaml")

DOMAINS = sorted(config["domains"])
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


def mask_chunks(wildcards):
    return expand(
        "results/masks/{domain}/chunk{chunk}",
        domain=wildcards.domain,
        chunk=range(N_MASK_CHUNKS),
    )


def run_config_hash():
    return config_hash(config)
