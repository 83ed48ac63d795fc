import pytest
import yaml

from hdlane.config import SCHEMA_PATH, load_config, validate_config
from hdlane.errors import InputError

from conftest import ROOT


def _walk(schema, path="config"):
    yield path, schema
    for name, sub in schema.get("properties", {}).items():
        yield from _walk(sub, f"{path}.{name}")


def test_every_schema_key_has_description_and_default_and_objects_are_closed():
    schema = yaml.safe_load(SCHEMA_PATH.read_text())
    for path, node in _walk(schema):
        if path == "config":
            continue
        assert node.get("description"), f"{path} has no description"
        assert "default" in node, f"{path} has no default"
        if node.get("type") == "object":
            assert node.get("additionalProperties") is False, f"{path} accepts unknown keys"


def test_workflow_schema_is_the_package_schema():
    assert (ROOT / "workflow" / "schemas" / "config.schema.yaml").resolve() == SCHEMA_PATH.resolve()


def test_shipped_configs_validate():
    for path in (ROOT / "config").glob("*.yaml"):
        load_config(path)


def test_empty_config_gets_every_default():
    config = validate_config({})
    assert config["masks"]["width"] == 384
    assert config["domains"]["source"]["camera"]["synthetic"]["hfov_deg"] == 80.0


@pytest.mark.parametrize("config, key", [
    ({"masks": {"widht": 3}}, "masks"),
    ({"masks": {"line_width_px": -2}}, "masks/line_width_px"),
    ({"domains": {"source": {"poses": {"n_frames": "many"}}}}, "domains/source/poses/n_frames"),
    ({"domains": {"source": {"map": {"kind": "opendrive"}}}}, "domains/source/map/kind"),
])
def test_wrong_config_names_the_key(config, key):
    with pytest.raises(InputError, match=f"config key '{key}'"):
        validate_config(config)
