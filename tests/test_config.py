import pytest
import yaml

from hdlane.config import SCHEMA_PATH, load_config, validate_config
from hdlane.errors import InputError

from conftest import ROOT


def _walk(schema, path="config"):
    yield path, schema
    for name, sub in schema.get("properties", {}).items():
        yield from _walk(sub, f"{path}.{name}")
    if isinstance(schema.get("additionalProperties"), dict):  # named entries (target domains)
        yield from _walk(schema["additionalProperties"], f"{path}.<name>")


def test_every_schema_key_has_description_and_default_and_objects_are_closed():
    schema = yaml.safe_load(SCHEMA_PATH.read_text())
    for path, node in _walk(schema):
        if path == "config":
            continue
        assert node.get("description"), f"{path} has no description"
        assert "default" in node, f"{path} has no default"
        if node.get("type") == "object":
            extra = node.get("additionalProperties")
            closed = extra is False or (isinstance(extra, dict) and extra.get("additionalProperties") is False)
            assert closed, f"{path} accepts unknown keys"


def test_workflow_schema_is_the_package_schema():
    assert (ROOT / "workflow" / "schemas" / "config.schema.yaml").resolve() == SCHEMA_PATH.resolve()


def test_shipped_configs_validate():
    for path in (ROOT / "config").glob("*.yaml"):
        load_config(path)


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
