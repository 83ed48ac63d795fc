"""Workflow configuration: safe YAML loading, JSON-schema validation with defaults, hashing.

The schema (``schema/config.schema.yaml`` in this package, one file per section beside it that
it refers to by relative ``$ref``; ``workflow/schemas/`` links to it) gives every key a
description and a default and forbids unknown keys, so a typo fails loudly with the key's path
instead of being ignored.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from .core.errors import InputError
from .core.schema import _section_schema, _validator_with_defaults, check_section, load_schema


def validate_config(config: dict[str, Any], where: str = "config") -> dict[str, Any]:
    """Fill defaults into (a copy of) ``config`` and validate it; errors name the key path."""
    config = copy.deepcopy(config if config is not None else {})
    if not isinstance(config, dict):
        raise InputError(where, "configuration must be a mapping")
    validator = _validator_with_defaults()(load_schema())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        err = errors[0]
        key = "/".join(str(p) for p in err.absolute_path) or "(top level)"
        raise InputError(where, f"config key '{key}': {err.message}")
    return config


def check_consistency(config: dict[str, Any]) -> None:
    """What the config alone decides across keys, checked before any job runs (``snakemake -n``
    fails on it), so a run does not stop hours in, after the generator has trained. Each refusal
    names the keys involved. Expects a validated config (defaults filled)."""
    from .experiments import (benchmark_source_domains, check_experiments, check_map_gaps, map_source_domains,
                              variant_generator_config)
    from .labels import slots_from_config

    check_generator_variants(config)  # before anything reads a variant's keys
    check_experiments(config)
    domains = config["domains"]
    masks = config["masks"]
    slots_from_config(masks)  # the schema holds them to the label contract too
    _check_generator(config["generator"], masks, "generator")
    for variant in config.get("generator_variants", {}):
        _check_generator(variant_generator_config(config, variant), masks, f"generator_variants.{variant}",
                         config["generator_variants"][variant])
    check_map_gaps(config)  # after the generators: masks.attributes off is first the attribute painter's error
    for name, domain in domains.items():
        where = f"domains.{name}"
        if domain.get("from_benchmark"):
            continue  # its frames are the benchmark's train split: checked below
        if domain["kind"] != "source" and domain["photos"]["kind"] != "render":
            raise InputError(f"{where}.photos.kind", f"'{domain['photos']['kind']}' is for the source domain; a "
                                                     f"target's own photos are read from {where}.benchmark.root")
        try:
            domain["photos"]["pattern"].format(frame_id="f000000")
        except (KeyError, IndexError, ValueError) as exc:
            raise InputError(f"{where}.photos.pattern", f"'{domain['photos']['pattern']}' is not a file name pattern "
                                                        f"with only {{frame_id}} in braces ({exc!r})") from None
        for part, kinds in (("map", ("lanelet2", "opendrive", "tiles")), ("poses", ("table",)), ("camera", ("file",)),
                            ("photos", ("folder", "table"))):
            block = domain[part]
            if block["kind"] in kinds:
                if not block["path"]:
                    raise InputError(f"{where}.{part}.path", f"{part} kind '{block['kind']}' needs a path")
                if not Path(block["path"]).exists():
                    raise InputError(block["path"], f"does not exist ({where}.{part}.path)")
        root = domain.get("benchmark", {}).get("root")
        if domain["kind"] != "source" and root:
            if not Path(root).is_dir():
                raise InputError(root, f"dataset root is not a folder ({where}.benchmark.root)")
            _check_dataset_root(domain["kind"], Path(root), domain["benchmark"], where)
            continue
        n_frames = domain["poses"]["n_frames"] if domain["poses"]["kind"] == "synthetic" else None
        if n_frames is not None:
            for key, value in (("render.n_chunks", domain["render"]["n_chunks"]), ("masks.n_chunks",
                                                                                 masks["n_chunks"])):
                if value > n_frames:
                    raise InputError(f"{where}.poses.n_frames", f"{n_frames} frames cannot fill {key} = {value} chunks")
        if domain["kind"] != "source" and n_frames is not None:
            bench = domain["benchmark"]
            need = bench["n_test"] + bench["n_val"] + bench["n_train"]
            if need > n_frames:
                raise InputError(f"{where}.benchmark", f"n_test + n_val + n_train = {need} frames but "
                                                       f"{where}.poses.n_frames is {n_frames}")
    if config["structure"]["rank"] > masks["n_rows"]:
        raise InputError("structure.rank", f"{config['structure']['rank']} eigenlanes from lanes sampled at "
                                           f"masks.n_rows = {masks['n_rows']} rows (rank <= n_rows)")
    for name in benchmark_source_domains(config):
        bench = domains[domains[name]["from_benchmark"]]
        n_train = None if bench["benchmark"]["root"] else bench["benchmark"]["n_train"]
        _check_source_frames(config, n_train, f"domains.{domains[name]['from_benchmark']}.benchmark.n_train", name)
    sources = map_source_domains(config)
    if not sources:
        return  # experiment_runs names this one
    source = domains[sources[0]]
    pre = config["source_preselection"]["n_frames"]
    n_frames = source["poses"]["n_frames"] if source["poses"]["kind"] == "synthetic" else None
    # (A pre-selection larger than the route keeps the whole route: not an error.)
    available = min(x for x in (pre, n_frames, float("inf")) if x is not None)
    _check_source_frames(config, None if available == float("inf") else available,
                         "source_preselection.n_frames" if pre is not None else "poses.n_frames", sources[0])


def _check_dataset_root(kind: str, root: Path, bench: dict[str, Any], where: str) -> None:
    """The files a real dataset root must have for the workflow to read it, named before any job
    runs (the readers check what is inside them)."""
    if kind == "culane":
        needed = ["list/test.txt", "list/test_split", "list/train_gt.txt", "list/val_gt.txt"]
        hint = "CULane's list/ folder"
    elif bench["layout"] == "official":
        labels = bench["tusimple_labels"]
        needed = ["clips", *labels["train"], *labels["val"], labels["test"]]
        hint = f"{where}.benchmark.tusimple_labels names the label files; layout 'converted' reads train_gt.txt"
    else:
        needed = ["train_gt.txt", "val_gt.txt", "label_data_val.json", "test_label.json"]
        hint = f"{where}.benchmark.layout 'converted'; 'official' reads TuSimple's download"
    for name in needed:
        if not (root / name).exists():
            raise InputError(root / name, f"does not exist, and the {kind} root of {where}.benchmark.root needs it "
                                          f"({hint})")


def check_generator_variants(config: dict[str, Any]) -> None:
    """Each generator variant as what it is, the generator block with the variant's keys changed:
    its keys must be generator keys and the changed block must pass the generator schema; a
    refusal names the variant's key (``generator_variants.<name>.<key>``)."""
    known = set(_section_schema("generator")["properties"])
    for name, own in config.get("generator_variants", {}).items():
        unknown = sorted(set(own) - known)
        if unknown:
            raise InputError(f"generator_variants.{name}.{unknown[0]}", "is not a key of the generator section "
                                                                       "(a variant changes generator keys)")
        changed = {k: v for k, v in own.items() if v is not None}
        try:
            check_section({**config["generator"], **changed}, "generator")
        except InputError as exc:
            where = str(exc.where)
            raise InputError(where.replace("generator", f"generator_variants.{name}", 1), exc.problem) from None


def _check_source_frames(config: dict[str, Any], available: float | None, count_key: str, domain: str) -> None:
    """A source's frame count against the validation blocks, K_scene and the synthesis chunks
    (``available`` None: not known before the run, e.g. a real dataset root)."""
    from .experiments import experiment_sources

    uses = [e for e in config["experiments"].values() if e["train"] in ("source", "synthetic")
            and domain in experiment_sources(config, e)]
    # The held-out blocks shrink to fit a short drive (hdlane.splits), but one frame cannot be both.
    if uses and available is not None and available < 2:
        raise InputError(count_key, f"{available:g} frame of {domain} leaves nothing to train on once the "
                                    "validation frames (detector.source_val_fraction) are held out")
    if not any(e["train"] == "synthetic" for e in uses):
        return
    k_scene = config["structure"]["K_scene"]
    if available is not None and k_scene > available:
        raise InputError("structure.K_scene", f"{k_scene} scenes to select from at most {available:g} frames of "
                                              f"{domain} ({count_key})")
    n_chunks = config["surroundings"]["n_chunks"]
    if n_chunks > k_scene:
        raise InputError("surroundings.n_chunks", f"{n_chunks} synthesis chunks for {k_scene} scenes "
                                                  "(structure.K_scene): some chunks would have nothing to paint")


def _check_generator(gen: dict[str, Any], masks: dict[str, Any], prefix: str,
                     own: dict[str, Any] | None = None) -> None:
    """The generator checks of one (variant's) generator config; a refusal names the key where the
    value was set (the variant's own key, else generator's)."""
    def where(key: str) -> str:
        if own is None or own.get(key) is not None:
            return f"{prefix}.{key}"
        return f"generator.{key} (as {prefix} uses it)"

    if gen["condition"] == "lanes_attributes" and not masks["attributes"]:
        raise InputError(where("condition"), "lanes_attributes conditions the generator on the marking-attribute "
                                             "maps, which masks.attributes: true writes (it is false)")
    if gen["name"] == "oasis" and gen["n_blocks"] > 6:
        raise InputError(where("n_blocks"), f"{gen['n_blocks']} SPADE blocks, but oasis has widths for at most 6")
    # OASIS upsamples n_blocks - 1 times from its latent grid; pix2pixHD downsamples n_downsample times.
    depth, depth_key = ((gen["n_downsample"], where("n_downsample")) if gen["name"] == "pix2pixhd"
                        else (gen["n_blocks"] - 1, where("n_blocks") + " - 1"))
    scale = 2 ** depth
    for key in ("width", "height"):
        if gen[key] % scale:
            raise InputError(where(key), f"{gen[key]} is not a multiple of 2^({depth_key}) = "
                                         f"{scale} (the latent grid is the image size / {scale})")
    if gen["lambda_diversity"] > 0 and gen["z_dim"] == 0 and gen["style_dim"] == 0:
        raise InputError(where("lambda_diversity"), f"{gen['lambda_diversity']} weights the change that the noise "
                                                    f"makes, but {where('z_dim')} and {where('style_dim')} are 0: "
                                                    "the generator has no noise")
    if gen["style_dim"] and gen["name"] != "pix2pixhd":
        raise InputError(where("style_dim"), f"{gen['style_dim']}: the style vector is a pix2pixhd option ("
                                             f"{gen['name']}'s SPADE layers already read a global noise vector)")
    if gen["diversity_scale"] > min(gen["width"], gen["height"]):
        raise InputError(where("diversity_scale"), f"{gen['diversity_scale']} is larger than the painted image "
                                                   f"({gen['width']} x {gen['height']})")
    if gen["keep_every"] and gen["keep_every"] % gen["checkpoint_every"]:
        raise InputError(where("keep_every"), f"{gen['keep_every']} is not a multiple of "
                                              f"{where('checkpoint_every')} ({gen['checkpoint_every']}); snapshots "
                                              "are copies of a written checkpoint")


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "config file does not exist")
    from .core.io import read_yaml  # lazily: hdlane.core.io loads pyarrow, which the workflow's start-up does not need

    data = read_yaml(path, "config file")
    if data is None:  # almost always a mistake (a truncated copy, the wrong file); Snakemake refuses it too
        raise InputError(path, "config file is empty (no keys, only comments or nothing); the defaults are "
                               "config/config.yaml")
    if overrides:
        data = deep_update(data, overrides)
    config = validate_config(data, str(path))
    try:
        check_consistency(config)
    except InputError as exc:
        raise InputError(path, f"{exc.where}: {exc.problem}") from None
    return config


def deep_update(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_update(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
