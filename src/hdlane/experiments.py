"""The experiment matrix of a config: which detectors are trained, on what, validated on what, and
scored on which targets. Snakemake's rules read it from here, so the matrix can be tested without
running the workflow.

* A **run** is one (experiment, detector, training domain, seed): ``<experiment>-<domain>-s<seed>``
  for the config's ``detector.name``, ``<experiment>-<detector>-<domain>-s<seed>`` for the other
  detectors an experiment trains (``experiments.<name>.detectors``, else the top-level
  ``detectors``, else ``[detector.name]``); its **label** in the tables is the experiment's name,
  or ``<experiment> - <detector>`` for the other detectors.
* Its **validation split** is that *of the domain it trains on*: the held-out source frames for
  ``source`` and ``synthetic`` runs (painted images have no photos of their own; their labels come
  from the source map), the target's own ``val`` split for ``target`` runs. Never a test split,
  never another domain.
* Its **budget** is ``steps`` optimizer steps of ``detector.batch_size`` images (the experiment's
  ``steps``, else ``detector.steps``): the same for every experiment unless a config says otherwise,
  so the training data is the only difference between the compared runs.
* **Evaluations**: source and synthetic runs on every target (except the benchmark their source is
  made of: a Table III run is never scored on its own benchmark), target runs on their own target,
  a domain-adaptation run (``adapt``: it also sees one target's unlabelled train images, never its
  labels) on that target only: ``<experiment>-<domain>-<target>-s<seed>``.
* A **source domain** is an HD map (world, masks, photos) or, with ``from_benchmark``, a target
  benchmark's train split (its images and seg labels; Table III as the paper ran it). An
  experiment's ``source`` picks one; null is the HD-map source, of which a config has exactly one.
* A **painting** is one generator trained on one source domain, named after the domain for the
  ``generator`` config and ``<domain>+<variant>`` for a ``generator_variants`` entry; a synthetic
  run paints with its experiment's ``generator`` (null: the domain's own). Scenes are the domain's,
  whichever generator paints them, so ``ours`` and ``ours_attributes`` train on the same scenes.
* An experiment's ``seeds`` are detector seeds: its runs share one painter. With ``painter_seeds``
  each seed also names a painter, the same generator config retrained from that generator seed
  (painting ``<painting>@p<seed>``; the config's own seed is the painting itself), and every painter
  is read by every detector seed: runs ``<experiment>-<domain>-p<painter seed>-s<seed>``. Its rows'
  sd and intervals then cover the painter's draw as well as the detector's.
"""

from __future__ import annotations

from typing import Any

from .core.errors import InputError


def source_domains(config: dict[str, Any]) -> list[str]:
    """Every domain a detector or generator learns from: HD-map sources and benchmark sources."""
    return sorted(d for d, c in config["domains"].items() if c["kind"] == "source")


def map_source_domains(config: dict[str, Any]) -> list[str]:
    """Sources built from an HD map (world, masks, rendered or own photos)."""
    return [d for d in source_domains(config) if not config["domains"][d].get("from_benchmark")]


def benchmark_source_domains(config: dict[str, Any]) -> list[str]:
    """Sources made of a target benchmark's train split (``from_benchmark``): Table III as the paper ran it."""
    return [d for d in source_domains(config) if config["domains"][d].get("from_benchmark")]


def learned_from(config: dict[str, Any], domain: str) -> str | None:
    """The target benchmark a source domain is made of (None: an HD-map source or a target)."""
    return config["domains"][domain].get("from_benchmark")


def benchmark_fed_sources(config: dict[str, Any], exp: dict[str, Any]) -> list[str]:
    """The source domains an experiment (or one of its runs: its ``train_domain``) trains on that
    are made of a benchmark's train split, whose labels carry no HD-map attributes."""
    sources = [exp["train_domain"]] if "train_domain" in exp else experiment_sources(config, exp)
    return [d for d in sources if learned_from(config, d)]


def experiment_sources(config: dict[str, Any], exp: dict[str, Any]) -> list[str]:
    """The source domains a source or synthetic experiment trains on: its ``source``, else the
    HD-map source."""
    return [exp["source"]] if exp.get("source") else map_source_domains(config)


def target_domains(config: dict[str, Any]) -> list[str]:
    return sorted(d for d, c in config["domains"].items() if c["kind"] != "source")


PAINTING_SEPARATOR = "+"
# Joins a painting to the generator seed of a painter retrain (an experiment's painter_seeds):
# "source@p1", "source+attributes@p2". Neither a domain nor a variant name may hold it.
PAINTER_SEED_SEPARATOR = "@p"


def painting_name(domain: str, variant: str | None, painter_seed: int | None = None) -> str:
    name = domain if not variant else f"{domain}{PAINTING_SEPARATOR}{variant}"
    return name if painter_seed is None else f"{name}{PAINTER_SEED_SEPARATOR}{painter_seed}"


def painting_parts(painting: str) -> tuple[str, str | None]:
    """``(domain, variant)`` of a painting name (variant None: the generator config's own); a painter
    retrain's seed is :func:`painting_painter_seed`'s."""
    painting = painting.partition(PAINTER_SEED_SEPARATOR)[0]
    domain, _, variant = painting.partition(PAINTING_SEPARATOR)
    return domain, variant or None


def painting_painter_seed(painting: str) -> int | None:
    """The generator seed a painting's name sets (a painter retrain), None: its config's own."""
    _, sep, seed = painting.partition(PAINTER_SEED_SEPARATOR)
    return int(seed) if sep else None


def painting_generator_config(config: dict[str, Any], painting: str) -> dict[str, Any]:
    """The whole generator config of a painting: its variant's, with a painter retrain's seed."""
    gen = variant_generator_config(config, painting_parts(painting)[1])
    seed = painting_painter_seed(painting)
    return gen if seed is None else {**gen, "seed": seed}


def experiment_paintings(config: dict[str, Any], exp: dict[str, Any], domain: str) -> list[tuple[int | None, str]]:
    """``(painter seed, painting)`` of each painter a synthetic experiment trains detectors on, for one
    source domain. Without ``painter_seeds``: one, the generator config's own painter (seed None).
    With them: one painter per generator seed, each a retrain of the same generator config; the seed
    the config already trains with is that painting itself, not a second copy of it."""
    variant = exp.get("generator")
    seeds = exp.get("painter_seeds")
    if not seeds:
        return [(None, painting_name(domain, variant))]
    own = variant_generator_config(config, variant)["seed"]
    return [(p, painting_name(domain, variant, None if p == own else p)) for p in seeds]


def variant_generator_config(config: dict[str, Any], variant: str | None) -> dict[str, Any]:
    """The generator config of a variant: ``generator`` with the variant's non-null keys changed."""
    gen = dict(config["generator"])
    if variant is not None:
        if variant not in config.get("generator_variants", {}):
            raise InputError("generator_variants", f"has no variant '{variant}'")
        gen.update({k: v for k, v in config["generator_variants"][variant].items() if v is not None})
    return gen


def feature_detector_run(config: dict[str, Any], painting: str) -> str | None:
    """The detector run whose encoder judges a painting's generator (its
    ``lambda_detector_features`` > 0): experiment ``detector_features_from``'s primary detector,
    first seed, trained on the painting's source domain. None when the term is off."""
    domain, variant = painting_parts(painting)
    gen = variant_generator_config(config, variant)
    if not gen.get("lambda_detector_features"):
        return None
    name = gen["detector_features_from"]
    exp = config["experiments"][name]  # check_experiments refused an unknown or unfit one
    return f"{name}-{domain}-s{exp['seeds'][0]}"


def _check_feature_detector(config: dict[str, Any], variant: str | None) -> None:
    gen = variant_generator_config(config, variant)
    if not gen.get("lambda_detector_features"):
        return
    name = gen["detector_features_from"]
    where = (f"generator_variants.{variant}.detector_features_from"
             if variant and config["generator_variants"][variant].get("detector_features_from") is not None
             else "generator.detector_features_from")
    exp = config["experiments"].get(name)
    if exp is None:
        raise InputError(where, f"'{name}' is not an experiment (known: {', '.join(sorted(config['experiments']))})")
    if exp["train"] != "source" or exp.get("adapt") or exp.get("source") is not None:
        raise InputError(where, f"the painter's judge must be a detector trained on its own source's photos alone "
                                f"(train: source, no adapt, no other source); '{name}' is not")
    if config["detector"]["name"] != "erfnet" or "erfnet" not in experiment_detectors(config, exp):
        raise InputError(where, f"the painter's judge is an ERFNet encoder; '{name}' trains no erfnet as the "
                                f"primary detector (detector.name {config['detector']['name']})")


def _check_occluders(config: dict[str, Any], exp: dict[str, Any], where: str) -> None:
    """An occluder-conditioned painter learns from the source photos' occluder masks, which only
    rendered photos of an HD-map source have."""
    for domain in experiment_sources(config, exp):
        if learned_from(config, domain):
            raise InputError(where, f"generator.occluders needs the source photos' occluder masks; the benchmark "
                                    f"source {domain} has none (its photos are the benchmark's)")
        kind = config["domains"][domain].get("photos", {}).get("kind", "render")
        if kind != "render":
            raise InputError(where, f"generator.occluders needs the source photos' occluder masks, which rendered "
                                    f"photos have; domains.{domain}.photos is a {kind} of photos without them")


def paintings(config: dict[str, Any]) -> list[str]:
    """Every painting a synthetic experiment trains on, in a fixed order (the domain's own first,
    then its variants, each variant's painter retrains after it)."""
    names = {painting for exp in config["experiments"].values() if exp["train"] == "synthetic"
             for d in experiment_sources(config, exp) for _, painting in experiment_paintings(config, exp, d)}

    def order(painting: str) -> tuple:
        domain, variant = painting_parts(painting)
        seed = painting_painter_seed(painting)
        return domain, variant or "", -1 if seed is None else seed

    return sorted(names, key=order)


def image_k(config: dict[str, Any], exp: dict[str, Any]) -> int:
    return exp["K_image"] or config["surroundings"]["K_image"]


def experiment_runs(config: dict[str, Any]) -> list[dict[str, Any]]:
    """Every detector to train, in a fixed order."""
    sources, targets = map_source_domains(config), target_domains(config)
    if len(sources) != 1:
        raise InputError("domains", f"needs exactly one HD-map domain of kind 'source' (no from_benchmark), "
                                    f"found {len(sources)}")
    primary = config["detector"]["name"]
    runs = []
    for name in sorted(config["experiments"]):
        exp = config["experiments"][name]
        domains = targets if exp["train"] == "target" else experiment_sources(config, exp)
        adapt = exp.get("adapt") or None
        # An adaptation run learns one target's unlabelled images: one run per target, scored there.
        adapt_targets = [t for t in targets if learned_from(config, domains[0]) != t] if adapt else [None]
        for detector in experiment_detectors(config, exp):
            other = "" if detector == primary else f"-{detector}"
            for domain in domains:
                val_domain = domain  # a source's held-out frames, a target's own val split
                painters = (experiment_paintings(config, exp, domain) if exp["train"] == "synthetic"
                            else [(None, None)])
                for adapt_target in adapt_targets:
                    towards = f"-{adapt_target}" if adapt_target else ""
                    for painter_seed, painting in painters:
                        by_painter = "" if painter_seed is None else f"-p{painter_seed}"
                        for seed in exp["seeds"]:
                            runs.append({
                                "id": f"{name}{other}-{domain}{towards}{by_painter}-s{seed}", "experiment": name,
                                "detector": detector, "label": name if not other else f"{name} - {detector}",
                                "train_domain": domain, "val_domain": val_domain,
                                "val_kind": config["domains"][val_domain]["kind"],
                                "seed": seed, "painter_seed": painter_seed, "train": exp["train"],
                                "scenes": exp["scenes"], "images": exp["images"], "K_image": image_k(config, exp),
                                "painting": painting,
                                "with_source_photos": bool(exp.get("with_source_photos")),
                                "augment": exp.get("augment"), "adapt": adapt, "adapt_target": adapt_target,
                                "steps": exp["steps"] or config["detector"]["steps"]})
    return runs


def run_training_config(config: dict[str, Any], run: dict[str, Any]) -> dict[str, Any]:
    """The detector training config of a run: its detector's options
    (:func:`hdlane.detector.training_config`) with what its experiment sets: steps, augmentation,
    adaptation."""
    from .detector import training_config

    cfg = training_config(config["detector"], run["detector"])
    cfg["steps"] = run["steps"]
    cfg["augment"] = run_augment(config, run)
    # An augmentation's ranges belong to the runs that use it: editing detector.stroke_gaps must
    # not retrain the runs without it.
    for block in AUGMENTATION_BLOCKS:
        if block not in (cfg.get("augment") or ()):
            cfg.pop(block, None)
    cfg["adapt"] = run.get("adapt")
    return cfg


def check_map_gaps(config: dict[str, Any]) -> None:
    """Every run that erases its paint where the HD map has none (augment map_gaps) has the map's
    paint to read: masks with attribute maps, a map source (names the key that asks for it)."""
    det = config["detector"]
    for name, exp in config["experiments"].items():
        if "map_gaps" not in run_augment(config, exp):
            continue
        where = f"experiments.{name}.augment" if exp.get("augment") is not None else \
            "detector.augment" if "map_gaps" in (det.get("augment") or []) else \
            f"detector.painted_augment (used by experiments.{name})"
        if exp["train"] not in ("source", "synthetic", "scene_photos"):
            raise InputError(where, f"map_gaps reads the HD map's paint beside each label; a {exp['train']} "
                                    f"run trains on a benchmark's labels, which have none")
        if not config["masks"]["attributes"]:
            raise InputError(where, "map_gaps reads the HD map's paint, which masks.attributes: true writes "
                                    "(it is false)")
        benchmark_fed = benchmark_fed_sources(config, exp)
        if benchmark_fed:
            raise InputError(where, f"map_gaps reads the HD map's paint, which the benchmark source "
                                    f"{benchmark_fed[0]} has not (its labels are lane slots only)")


def run_augment(config: dict[str, Any], exp: dict[str, Any]) -> list[str]:
    """The augmentations a run of experiment ``exp`` (or the run itself) trains with: the
    experiment's ``augment`` when it names one, else ``detector.augment`` — and, for paintings of an
    HD map's masks (train: synthetic from a map source), ``detector.painted_augment`` besides."""
    if exp.get("augment") is not None:
        return list(exp["augment"])
    det = config["detector"]
    out = list(det.get("augment") or [])
    if exp["train"] == "synthetic" and not benchmark_fed_sources(config, exp):
        out += [a for a in det.get("painted_augment") or [] if a not in out]
    return out


# detector.<name> blocks that hold the ranges of augmentation <name>.
AUGMENTATION_BLOCKS = ("photometric", "randconv", "stroke_gaps")


def experiment_detectors(config: dict[str, Any], exp: dict[str, Any]) -> list[str]:
    """The detectors an experiment trains: its own list, else the config's, else detector.name."""
    return list(exp.get("detectors") or config.get("detectors") or [config["detector"]["name"]])


def evaluations(config: dict[str, Any], runs: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """(run, target) pairs scored."""
    runs = experiment_runs(config) if runs is None else runs
    return [{**r, "target": t} for r in runs for t in target_domains(config)
            if (r["train_domain"] == t if r["train"] == "target" else
                r["adapt_target"] == t if r.get("adapt_target") else learned_from(config, r["train_domain"]) != t)]


def check_experiments(config: dict[str, Any]) -> None:
    """What the config alone decides, checked before any job runs (names the key)."""
    n_cand = config["surroundings"]["n_candidates"]
    det = config["detector"]
    keypoint_runs = sorted(name for name, exp in config["experiments"].items()
                           if "ganet_small" in experiment_detectors(config, exp))
    for key in ("input_height", "input_width"):
        own = det.get("ganet", {}).get(key)
        value, where = (own, f"detector.ganet.{key}") if own is not None else (det[key], f"detector.{key}")
        if keypoint_runs and value % 32:
            raise InputError(where, f"{value} is not a multiple of 32, which ganet_small needs "
                                    f"(trained by experiments {', '.join(keypoint_runs)})")
    if det.get("adapt"):
        raise InputError("detector.adapt", "is set per experiment (experiments.<name>.adapt), which says the target "
                                           "each run adapts to")
    for name, domain in config["domains"].items():
        bench = domain.get("from_benchmark")
        if bench is None:
            continue
        if domain["kind"] != "source":
            raise InputError(f"domains.{name}.from_benchmark", f"is for a domain of kind 'source'; {name} is a "
                                                               f"{domain['kind']} target")
        if config["domains"].get(bench, {}).get("kind", "source") == "source":
            targets = ", ".join(target_domains(config)) or "none"
            raise InputError(f"domains.{name}.from_benchmark", f"'{bench}' is not a target domain (targets: {targets})")
    for name, exp in config["experiments"].items():
        source = exp.get("source")
        if source is not None:
            if exp["train"] == "target":
                raise InputError(f"experiments.{name}.source", "a target experiment trains on each target's own "
                                                               "train split; source is for train: source / synthetic")
            if config["domains"].get(source, {}).get("kind") != "source":
                known = ", ".join(source_domains(config))
                raise InputError(f"experiments.{name}.source", f"'{source}' is not a source domain (sources: {known})")
        if exp.get("with_source_photos") and exp["train"] != "synthetic":
            raise InputError(f"experiments.{name}.with_source_photos", f"adds the source photos to a painted set; "
                                                                       f"a {exp['train']} experiment has none")
        if exp.get("adapt"):
            if exp["train"] != "source":
                raise InputError(f"experiments.{name}.adapt", f"adapts a source-trained detector to a target; "
                                                              f"{name} trains on {exp['train']}")
            keypoint = [d for d in experiment_detectors(config, exp) if d in ("ganet_small",)]
            if keypoint:
                raise InputError(f"experiments.{name}.adapt", f"adaptation losses act on slot probabilities, which "
                                                              f"{keypoint[0]} has not (erfnet only)")
        variant = exp.get("generator")
        if variant is not None and variant not in config.get("generator_variants", {}):
            known = ", ".join(sorted(config.get("generator_variants", {}))) or "none"
            raise InputError(f"experiments.{name}.generator", f"'{variant}' is not in generator_variants "
                                                              f"(known: {known})")
        if variant is not None and exp["train"] != "synthetic":
            raise InputError(f"experiments.{name}.generator", f"a {exp['train']} experiment paints nothing; "
                                                              "generator is for train: synthetic")
        if exp.get("painter_seeds") and exp["train"] != "synthetic":
            raise InputError(f"experiments.{name}.painter_seeds", f"a {exp['train']} experiment paints nothing; "
                                                                  "painter_seeds is for train: synthetic")
        cond = variant_generator_config(config, variant)["condition"]  # an unknown variant was refused above
        benchmark_fed = benchmark_fed_sources(config, exp)
        if exp["train"] == "synthetic" and cond == "lanes_attributes" and benchmark_fed:
            where = f"experiments.{name}.generator" if variant else "generator.condition"
            raise InputError(where, f"lanes_attributes needs the HD map's marking attributes, which the benchmark "
                                    f"source {benchmark_fed[0]} has not (its labels are lane slots only)")
        if exp["train"] == "synthetic" and variant_generator_config(config, variant).get("occluders"):
            _check_occluders(config, exp, f"experiments.{name}.generator" if variant else "generator.occluders")
        if exp["train"] == "synthetic":
            _check_feature_detector(config, variant)
        if exp["train"] == "synthetic" and image_k(config, exp) > n_cand:
            key = f"experiments.{name}.K_image" if exp["K_image"] else \
                f"surroundings.K_image (used by experiments.{name})"
            raise InputError(key, f"{image_k(config, exp)} images per scene but surroundings.n_candidates is {n_cand}")
