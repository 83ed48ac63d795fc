import pytest
import yaml

from hdlane.config import load_config, validate_config
from hdlane.core.schema import SCHEMA_DIR, SCHEMA_PATH, SCHEMA_SECTIONS, check_section, load_schema
from hdlane.config_docs import reference_markdown, resolve_ref
from hdlane.core.errors import InputError
from hdlane.experiments import variant_generator_config

from conftest import ROOT


def _walk(schema, path="config", root=None):
    root = schema if root is None else root
    schema = resolve_ref(schema, root)
    yield path, schema
    for name, sub in schema.get("properties", {}).items():
        yield from _walk(sub, f"{path}.{name}", root)
    if isinstance(schema.get("additionalProperties"), dict):  # named entries (target domains)
        yield from _walk(schema["additionalProperties"], f"{path}.<name>", root)


def test_every_schema_key_has_description_and_default_and_objects_are_closed():
    schema = load_schema()
    for path, node in _walk(schema):
        if path == "config":
            continue
        assert node.get("description"), f"{path} has no description"
        assert "default" in node, f"{path} has no default"
        if node.get("type") == "object":
            extra = node.get("additionalProperties")
            extra = resolve_ref(extra, schema) if isinstance(extra, dict) else extra
            closed = extra is False or (isinstance(extra, dict) and extra.get("additionalProperties") is False)
            # A generator variant takes the generator section's keys, checked by the library
            # (test_a_generator_variant_is_checked_as_the_generator_block_with_its_keys_changed).
            keys_of_generator = [n.get("x-keys-of") == "generator" for n in (node, extra) if isinstance(n, dict)]
            closed = closed or any(keys_of_generator)
            assert closed, f"{path} accepts unknown keys"


def test_workflow_schema_is_the_package_schema():
    assert (ROOT / "workflow" / "schemas" / "config.schema.yaml").resolve() == SCHEMA_PATH.resolve()


def test_shipped_configs_validate(tmp_path):
    from real_layouts import write_culane_root, write_tusimple_root

    shipped = sorted((ROOT / "config").glob("*.yaml"))
    assert {"config.yaml", "smoke.yaml", "paper.yaml", "gpu.yaml", "real.yaml"} <= {p.name for p in shipped}
    for path in shipped:
        if path.name != "real.yaml":
            load_config(path)
    # real.yaml names the two dataset roots a user sets: refused until they exist, valid once they do
    with pytest.raises(InputError, match="/data/CULane: dataset root is not a folder .domains.culane.benchmark.root"):
        load_config(ROOT / "config" / "real.yaml")
    roots = {"culane": write_culane_root(tmp_path / "CULane", 2, 1, 9),
             "tusimple": write_tusimple_root(tmp_path / "TuSimple", {"0313": 2, "0531": 1, "0601": 1}, 1)}
    load_config(ROOT / "config" / "real.yaml", {"domains": {d: {"benchmark": {"root": str(r)}} for d, r in roots.items()}})


def test_target_domains_are_validated_like_the_source():
    with pytest.raises(InputError, match="domains/culane/render"):
        validate_config({"domains": {"source": {}, "culane": {"kind": "culane", "render": {"colour": 1}}}})


def test_empty_config_gets_every_default():
    config = validate_config({})
    assert config["masks"]["width"] == 384
    assert config["domains"]["source"]["camera"]["synthetic"]["hfov_deg"] == 80.0


@pytest.mark.parametrize("config, key", [
    ({"masks": {"widht": 3}}, "masks"),
    ({"masks": {"line_width_px": -2}}, "masks/line_width_px"),
    ({"domains": {"source": {"poses": {"n_frames": "many"}}}}, "domains/source/poses/n_frames"),
    ({"domains": {"source": {"map": {"kind": "shapefile"}}}}, "domains/source/map/kind"),
])
def test_wrong_config_names_the_key(config, key):
    with pytest.raises(InputError, match=f"config key '{key}'"):
        validate_config(config)


def _nodes(node):
    yield node
    for value in (node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()):
        yield from _nodes(value)


def test_domain_block_is_defined_once():
    """Source and target domains share one definition ($defs/domain): a copy of the block would
    drift (a key added to one copy only)."""
    schema = load_schema()
    domain = schema["$defs"]["domain"]
    domains = schema["properties"]["domains"]
    for where, site in (("domains.source", domains["properties"]["source"]),
                        ("domains.<name>", domains["additionalProperties"])):
        assert site.get("$ref") == "#/$defs/domain", f"{where} does not reference $defs/domain"
        assert not {"properties", "additionalProperties", "type"} & set(site), f"{where} redefines the domain block"
    copies = [node for node in _nodes(schema)
              if isinstance(node, dict) and node.get("properties") == domain["properties"]]
    assert len(copies) == 1, f"the domain block is in the schema {len(copies)} times"
    # The text too (a YAML anchor/alias copy would load as one dict but is still a second place to read).
    texts = [p.read_text() for p in SCHEMA_DIR.glob("*.yaml")]
    assert sum(t.count("Seed of everything random in this domain.") for t in texts) == 1


def test_source_and_target_domains_get_the_same_defaults():
    config = validate_config({"domains": {"source": {}, "culane": {"kind": "culane"}}})
    source, target = config["domains"]["source"], config["domains"]["culane"]
    keys = set(load_schema()["$defs"]["domain"]["properties"])
    assert set(source) == set(target) == keys
    assert (source["kind"], target["kind"]) == ("source", "culane")
    assert {k: v for k, v in source.items() if k != "kind"} == {k: v for k, v in target.items() if k != "kind"}


def test_snakemake_validate_follows_the_domain_ref():
    from snakemake.utils import validate

    config = {"domains": {"source": {}, "culane": {"kind": "culane"}}}
    validate(config, schema=str(SCHEMA_PATH))
    assert config == validate_config({"domains": {"source": {}, "culane": {"kind": "culane"}}})


def test_each_section_is_its_own_schema_file_and_every_file_is_used():
    """The schema is split by section: the top file refers to one file per section (relative $ref,
    which Snakemake's validate and the library both follow), and holds no section's keys itself."""
    top = yaml.safe_load(SCHEMA_PATH.read_text())
    referenced = {node["$ref"].partition("#")[0] for node in _nodes(top) if isinstance(node, dict)
                  and isinstance(node.get("$ref"), str) and not node["$ref"].startswith("#")}
    files = {p.name for p in SCHEMA_DIR.glob("*.schema.yaml")} - {SCHEMA_PATH.name}
    assert referenced == files
    for name, node in top["properties"].items():
        if isinstance(node.get("default"), dict) and name != "domains":  # a section of keys
            assert node.get("$ref") == f"{name}.schema.yaml#/$defs/{name}" and "properties" not in node, name
    # Snakemake's validate reads the files itself; it fills every section's defaults as the library does.
    from snakemake.utils import validate

    config = {"detector": {"steps": 7}}
    validate(config, schema=str(ROOT / "workflow" / "schemas" / "config.schema.yaml"))
    assert config == validate_config({"detector": {"steps": 7}})
    detector_keys = load_schema()["properties"]["detector"]["properties"]
    assert config["detector"]["batch_size"] == detector_keys["batch_size"]["default"]


@pytest.mark.parametrize("domains, key", [
    ({"source": {"bogus": 1}}, "domains/source"),
    ({"source": {}, "culane": {"kind": "culane", "bogus": 1}}, "domains/culane"),
    ({"source": {"camera": {"synthetic": {"bogus": 1}}}}, "domains/source/camera/synthetic"),
    ({"source": {}, "culane": {"kind": "culane", "render": {"bogus": 1}}}, "domains/culane/render"),
])
def test_unknown_domain_key_is_refused_with_its_path(domains, key):
    with pytest.raises(InputError, match=f"config key '{key}': .*'bogus' was unexpected"):
        validate_config({"domains": domains})


@pytest.mark.parametrize("where", sorted(SCHEMA_SECTIONS))
def test_schema_sections_point_at_schema_blocks(where):
    """check_section walks SCHEMA_SECTIONS' paths through the schema's keywords (no $ref)."""
    check_section({}, where)


def test_the_configuration_reference_is_the_schemas():
    """docs/configuration.md is generated; editing the schema without regenerating it fails here."""
    committed = (ROOT / "docs" / "configuration.md").read_text()
    assert committed == reference_markdown(), "docs/configuration.md is stale: hdlane config-docs --out docs/configuration.md"
    schema = load_schema()
    for path, node in _walk(schema):  # every key the workflow validates has its row (domains once, as <d>)
        if path.count(".") and not node.get("properties") and not isinstance(node.get("additionalProperties"), dict):
            key = path.removeprefix("config.").replace("domains.source.", "domains.<d>.")
            if not key.startswith("domains.<name>"):
                assert f"| `{key}` |" in committed, key


def _fixed_keys(config, schema, path=""):
    """(dotted key, value, schema node) of every key config sets in a section of fixed keys; the
    maps of user-named entries (domains, experiments, generator variants) are left out."""
    for name, value in config.items():
        node = resolve_ref(schema["properties"][name], ROOT_SCHEMA) if name in schema.get("properties", {}) else None
        if node is None:
            continue
        key = f"{path}.{name}" if path else name
        if isinstance(value, dict) and node.get("properties") and not isinstance(node.get("additionalProperties"), dict):
            yield from _fixed_keys(value, node, key)
        elif not isinstance(node.get("additionalProperties"), dict):
            yield key, value, node


ROOT_SCHEMA = load_schema()


def test_the_schema_defaults_are_the_default_configs_values():
    """One owner per default: a key config/config.yaml sets has that value as its schema default, so
    a config file that leaves the key out (a library call, a user's own file) gets what the default
    run uses."""
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    checked = {key: (value, node["default"]) for key, value, node in _fixed_keys(config, ROOT_SCHEMA)}
    assert {"generator.name", "detector.steps", "structure.K_scene", "masks.attributes"} <= set(checked)
    differ = {key: pair for key, pair in checked.items() if pair[0] != pair[1]}
    assert not differ, differ


def test_config_docs_command_prints_the_reference(capsys):
    from hdlane.cli import main

    assert main(["config-docs"]) == 0
    assert capsys.readouterr().out == reference_markdown()


def test_a_generator_variant_is_checked_as_the_generator_block_with_its_keys_changed():
    base = load_config(ROOT / "config" / "config.yaml")
    # A variant's keys are the generator's, and their ranges are the generator schema's.
    with pytest.raises(InputError, match=r"generator_variants.attributes.iteration: is not a key of the generator"):
        load_config(ROOT / "config" / "config.yaml", {"generator_variants": {"attributes": {"iteration": 10}}})
    with pytest.raises(InputError, match=r"generator_variants.attributes.iterations: 0 is less than the minimum"):
        load_config(ROOT / "config" / "config.yaml", {"generator_variants": {"attributes": {"iterations": 0}}})
    with pytest.raises(InputError, match=r"generator_variants.big.name: 'stylegan' is not one of"):
        load_config(ROOT / "config" / "config.yaml", {"generator_variants": {"big": {"name": "stylegan"}}})
    # A key the variant leaves out is the user's generator value, not the schema's default.
    config = load_config(ROOT / "config" / "config.yaml", {"generator": {"iterations": 77},
                                                          "generator_variants": {"late": {"lr_g": 0.001}}})
    assert config["generator_variants"]["late"] == {"lr_g": 0.001}
    assert variant_generator_config(config, "late")["iterations"] == 77 != base["generator"]["iterations"]


def test_parameter_dataclasses_default_to_the_schema():
    """A block read from a config is filled from the schema; a dataclass built by hand (tests,
    benchmarks) gets the same values, so the two cannot drift apart."""
    import dataclasses

    from hdlane.core.schema import with_section_defaults
    from hdlane.maps.synthetic import RoadConvention
    from hdlane.masks.from_map import MaskSpec
    from hdlane.photos.style import StyleSpace

    for cls, section in ((MaskSpec, "masks"), (RoadConvention, "world road convention"), (StyleSpace, "render style")):
        schema = with_section_defaults({}, section)
        for f in dataclasses.fields(cls):
            assert f.name in schema, f"{cls.__name__}.{f.name} is not a key of the schema's {section}"
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            expected = schema[f.name]
            expected = tuple(expected) if isinstance(expected, list) else expected
            assert default == expected, f"{cls.__name__}.{f.name} = {default!r}, the schema's {section} says {expected!r}"
        assert cls.from_dict({}) == cls()
